"""A learned value of the next steps, for the planner's leaves, mixed with their rollouts
or in their place (``planner.value_weight``).

A rollout from a leaf with h steps left to the search's horizon is one noisy sample of
the return of those h steps, and with learned models each of its steps is a model's
guess. ``ValueModel`` estimates that return's expectation directly, from the agent's
own episodes: V(s, h) = E[return of the next h steps from s], -1 per step before a
capture, for h = 1..horizon (the search's ``planner.depth``). It reads only states and
rewards the agent observed, so it knows neither the team nor the rules.
"""
from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from torch import nn

from adhoc_torchrl.learning.buffer import buffer_contents, make_transition_buffer, restore_buffer
from adhoc_torchrl.learning.config import LearnerConfig
from adhoc_torchrl.learning.features import relative_state_features
from adhoc_torchrl.learning.networks import mlp
from adhoc_torchrl.seeding import stream, stream_seed


class ValueModel(nn.Module):
    """V(s, 1..horizon) at once, one output per horizon, from the prey-centred offsets of
    the four predators (the pursuit world is the same seen from any cell of the torus)."""

    def __init__(self, size: int, hidden: int, horizon: int):
        super().__init__()
        self.size, self.horizon = size, horizon
        self.net = mlp(2 * 4, horizon, hidden)

    def forward(self, positions: torch.Tensor) -> torch.Tensor:
        """positions [B, 5, 2] -> the return of the next h steps for h = 1..horizon [B, horizon]."""
        return self.net(relative_state_features(positions, self.size) / self.size) * self.horizon

    @torch.inference_mode()
    def leaf_value(self, positions: torch.Tensor, steps: torch.Tensor) -> torch.Tensor:
        """``planning.types.LeafValue``: the search's leaf states [B, 5, 2] and the steps left to its horizon [B] (1..horizon)."""
        return self(positions).gather(1, (steps - 1).unsqueeze(1)).squeeze(1)


def steps_to_end(episode: TensorDictBase) -> TensorDict:
    """Per transition of one episode ([T], in order): ``"positions"``, ``"to_go"`` (the
    steps until the episode ended, this one included) and ``"captured"`` (whether it
    ended in a capture rather than at the step limit or unfinished)."""
    length = episode.shape[0]
    captured = bool(episode.get(("next", "terminated"))[-1])
    return TensorDict(
        positions=episode.get("positions"),
        to_go=torch.arange(length, 0, -1, device=episode.device),
        captured=torch.full((length,), captured, device=episode.device),
        batch_size=[length],
    )


def value_targets(to_go: torch.Tensor, captured: torch.Tensor, steps: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The return of the next ``steps`` steps, and where it is known: (target [B], known [B]).

    An episode that ends in a capture after ``to_go`` steps returns -min(steps, to_go - 1)
    (the capturing step scores 0); one cut off after ``to_go`` non-capturing steps returns
    -steps for ``steps <= to_go`` and is unknown beyond."""
    target = torch.where(captured, -torch.minimum(steps, to_go - 1), -steps).float()
    return target, captured | (steps <= to_go)


class ValueLearner:
    """``ValueModel``, its Adam and its data, learned after each training episode: one
    pass over every episode so far, in batches of ``batch_size``, each transition scored on
    every horizon its return is known for. Its weights and batch order come from the run
    seed's ``learner_value`` stream, so the other models learn exactly as they do without it."""

    def __init__(self, size: int, hidden: int, horizon: int, lr: float, batch_size: int, capacity: int, seed: int,
                 device: torch.device | str = "cpu"):
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(stream_seed(seed, "learner_value"))
            self.model = ValueModel(size, hidden, horizon).to(device)
        self.optimizer = torch.optim.Adam(self.model.parameters(), lr=lr)
        self.generator = stream(seed, "learner_value")
        self.buffer = make_transition_buffer(capacity, batch_size, self.generator, device)

    @classmethod
    def of_learner(cls, size: int, config: LearnerConfig, horizon: int, seed: int,
                   device: torch.device | str = "cpu") -> "ValueLearner":
        """The value a run's learner settings give: their width, step size, batch and capacity."""
        return cls(size, config.hidden, horizon, config.lr, config.batch_size, config.capacity, seed, device)

    def learn(self, episode: TensorDictBase) -> dict[str, float]:
        """Add one episode's transitions (``rollout_transitions`` layout), then one pass: -> ``loss/value``."""
        self.buffer.extend(steps_to_end(episode))
        total, batches = 0.0, 0
        steps = torch.arange(1, self.model.horizon + 1, device=episode.device)  # [H]
        for batch in self.buffer:
            target, known = value_targets(batch.get("to_go").unsqueeze(1), batch.get("captured").unsqueeze(1), steps)  # [B, H]
            error = (self.model(batch.get("positions")) - target) / self.model.horizon
            loss = (error.square() * known).sum() / known.sum().clamp(min=1)
            self.optimizer.zero_grad()
            loss.backward()
            self.optimizer.step()
            total, batches = total + loss.item(), batches + 1
        return {"loss/value": total / max(batches, 1)}

    def state_dict(self) -> dict:
        return {
            "model": self.model.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "data": buffer_contents(self.buffer),
            "generator": self.generator.get_state(),
        }

    def load_state_dict(self, state: dict) -> None:
        self.model.load_state_dict(state["model"])
        self.optimizer.load_state_dict(state["optimizer"])
        restore_buffer(self.buffer, state["data"])
        self.generator.set_state(state["generator"])


def episodes_of(transitions: TensorDictBase) -> list[TensorDictBase]:
    """A learner's buffer contents ([n], episode after episode, as stored before the
    buffer first wrapped) split into its episodes; an unfinished last one is dropped."""
    ends = transitions.get(("next", "done")).reshape(-1).nonzero().squeeze(1).tolist()
    starts = [0, *[end + 1 for end in ends[:-1]]]
    return [transitions[start : end + 1] for start, end in zip(starts, ends)]
