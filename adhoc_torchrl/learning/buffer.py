"""Every transition the ad hoc agent observed, in a TorchRL replay buffer.

A transition is one step of an ``AdHocEnv`` rollout, under the env's keys:
``"positions"``, ``"action"`` (the ad hoc agent's), ``("next",
"teammate_action")`` (what teammates 1..3 were seen to do), ``("next",
"positions")``, ``("next", "reward")``, ``("next", "terminated")``,
``("next", "truncated")``, ``("next", "done")``, plus ``"joint_action"``
([n, 4], the ad hoc action followed by the teammates'), which the world model
reads.
"""
from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import LazyTensorStorage, SamplerWithoutReplacement, TensorDictReplayBuffer

ROLLOUT_KEYS = (
    "positions",
    "action",
    ("next", "teammate_action"),
    ("next", "positions"),
    ("next", "reward"),
    ("next", "terminated"),
    ("next", "truncated"),
    ("next", "done"),
)
TRANSITION_KEYS = (*ROLLOUT_KEYS, "joint_action")


def rollout_transitions(rollout: TensorDictBase) -> TensorDict:
    """The real transitions of a rollout, flattened: batch [..., T] -> [n].

    Time is the last batch dimension (TorchRL's layout); each leading index is
    one episode, and its steps after the first done are dropped (a rollout
    that goes on past a done carries a reset episode, or nothing, there).
    Order is kept: episode by episode, step by step.
    """
    missing = [key for key in ROLLOUT_KEYS if key not in rollout.keys(include_nested=True)]
    if missing:
        raise KeyError(f"rollout lacks {missing}: expected an AdHocEnv rollout holding {list(ROLLOUT_KEYS)}")
    if rollout.batch_dims < 1:
        raise ValueError("rollout has no time dimension: expected batch [..., T]")
    done = rollout.get(("next", "done")).reshape(rollout.batch_size).long()  # [..., T]
    keep = (done.cumsum(-1) - done) == 0  # no done strictly before this step
    transitions = rollout.select(*ROLLOUT_KEYS)[keep]  # [n]
    joint = torch.cat((transitions.get("action").unsqueeze(-1), transitions.get(("next", "teammate_action"))), -1)
    return transitions.set("joint_action", joint)


def make_transition_buffer(
    capacity: int = 100_000, batch_size: int = 64, generator: torch.Generator | None = None,
    device: torch.device | str = "cpu",
) -> TensorDictReplayBuffer:
    """A buffer whose iteration is one shuffled epoch over what it holds.

    ``capacity`` defaults to the thesis's whole run (200 episodes of at most
    500 steps); beyond it the oldest transitions are overwritten.
    """
    for name, value in (("capacity", capacity), ("batch_size", batch_size)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"{name}={value!r} is invalid: must be a positive integer")
    return TensorDictReplayBuffer(
        storage=LazyTensorStorage(capacity, device=device),  # where the models learn
        sampler=SamplerWithoutReplacement(drop_last=False),
        batch_size=batch_size,
        generator=generator,
    )


def buffer_contents(buffer: TensorDictReplayBuffer) -> TensorDict | None:
    """What ``buffer`` holds, for a checkpoint: a copy (a view would save all the storage), or None."""
    stored = len(buffer)
    return buffer[:stored].clone() if stored else None


def restore_buffer(buffer: TensorDictReplayBuffer, contents: TensorDict | None) -> None:
    """Make ``buffer`` hold exactly ``contents`` (``buffer_contents``'s answer)."""
    buffer.empty()
    if contents is not None:
        buffer.extend(contents)
