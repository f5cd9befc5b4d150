"""One seeding block: every random stream of a run, derived from its ``seed`` by purpose.

Each stream gets its own torch generator (or, for code that draws from the global
RNG, its own seed), so adding a draw to one never shifts another, and two streams never
start equal. Purposes split the run seed as ``seed * SPLIT + k``: for any one
run seed they all differ. Two are derived otherwise: the training env is
seeded with the run seed itself, and each evaluation with the run seed and its
checkpoint.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import torch

SPLIT = 1_000_003  # a prime above any purpose's offset

STREAMS: dict[str, int | None] = {
    "env": None,  # the training env's dynamics and teammates: the run seed itself
    "agent": 17,  # the ad hoc agent: exploration, planner sampling, its random moves
    "dqn_buffer": 29,  # DQN's replay sampling
    "learner_weights": 31,  # the learned models' initial weights
    "learner_batches": 37,  # the learned models' batch order
    "dqn": 41,  # DQN's initial weights and epsilon-greedy draws (TorchRL's modules draw from the global RNG)
    "library": 43,  # the library agent's spawned teammate models: their batch order
    "truth": 47,  # the models-against-the-truth metric: its subsample, team draws and model samples
    "learner_value": 53,  # the planner's learned leaf value (planner.value_weight): its initial weights and batch order
}


MAX_SEED = (2**64 - 1 - max(k for k in STREAMS.values() if k is not None)) // SPLIT  # every stream fits torch's 64 bits


def stream_seed(seed: int, purpose: str) -> int:
    """The seed of stream ``purpose`` (a key of ``STREAMS``) in the run seeded ``seed``."""
    if purpose not in STREAMS:
        raise ValueError(f"stream {purpose!r} is unknown: choose one of {', '.join(STREAMS)}")
    offset = STREAMS[purpose]
    return int(seed) if offset is None else int(seed) * SPLIT + offset


def stream(seed: int, purpose: str, device: "torch.device | str" = "cpu") -> "torch.Generator":
    """A fresh generator for stream ``purpose``."""
    import torch  # here: the config checks import this module before torch is loaded

    return torch.Generator(device=device).manual_seed(stream_seed(seed, purpose))


def evaluation_seed(seed: int, after_episodes: int) -> int:
    """The evaluation env's stream after ``after_episodes`` training episodes: fixed
    by the run seed and the checkpoint alone, so an evaluation replays exactly."""
    return (int(seed) * 7919 + int(after_episodes)) % (2**63)
