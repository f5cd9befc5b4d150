"""The ad hoc agent's online learning of its two models (thesis §5.3).

After each episode its transitions go into the replay buffer and the models
take ``epochs`` passes of Adam over the buffer (``data="buffer"``, SPEC.md §6)
or over that episode alone (``data="episode"``, the thesis text's variant).
"""
from __future__ import annotations

from typing import Iterator

import torch
from tensordict import TensorDictBase

from adhoc_torchrl.learning.buffer import make_transition_buffer, rollout_transitions
from adhoc_torchrl.learning.losses import TeammateLoss, make_world_model_loss
from adhoc_torchrl.learning.metrics import model_metrics
from adhoc_torchrl.learning.config import LearnerConfig
from adhoc_torchrl.learning.models import TeammateModel, make_world_model
from adhoc_torchrl.envs.rules import check_size
from adhoc_torchrl.seeding import stream, stream_seed

class OnlineLearner:
    """The teammate and world models, their losses, one Adam, and the buffer.

    The two models share no parameters, so one Adam on the summed losses is
    the same as one Adam each. Everything random (initial weights, batch
    order) comes from the run seed's ``learner_weights`` and ``learner_batches``
    streams; the global RNG is left as it was.
    """

    def __init__(self, size: int, config: LearnerConfig | None = None, seed: int = 0):
        self.size = check_size(size)
        self.config = config or LearnerConfig()
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(stream_seed(seed, "learner_weights"))
            self.teammate_model = TeammateModel(size, self.config.hidden, self.config.teammate_model)
            self.world_model = make_world_model(self.config.world_model, size, self.config.hidden)
        self.teammate_loss = TeammateLoss(self.teammate_model)
        self.world_loss = make_world_model_loss(self.world_model, self.config.capture_weight)
        params = [*self.teammate_model.parameters(), *self.world_model.parameters()]
        self.optimizer = torch.optim.Adam(params, lr=self.config.lr)
        self.generator = stream(seed, "learner_batches")
        self.buffer = make_transition_buffer(self.config.capacity, self.config.batch_size, self.generator)
        self.episodes = 0

    def _batches(self, episode: TensorDictBase) -> Iterator[TensorDictBase]:
        if self.config.data == "buffer":
            yield from self.buffer  # one shuffled pass
            return
        order = torch.randperm(episode.shape[0], generator=self.generator)
        for start in range(0, episode.shape[0], self.config.batch_size):
            yield episode[order[start : start + self.config.batch_size]]

    def observe(self, rollout: TensorDictBase) -> dict[str, float]:
        """Learn from one finished episode (an ``AdHocEnv`` rollout): -> mean losses and counts."""
        return self.learn(rollout_transitions(rollout))

    def learn(self, episode: TensorDictBase) -> dict[str, float]:
        """Learn from one episode's transitions (``rollout_transitions`` layout)."""
        if episode.shape[0] == 0:
            raise ValueError("rollout holds no transitions: nothing to learn from")
        self.buffer.extend(episode)
        self.episodes += 1
        totals: dict[str, float] = {}
        steps = 0
        for _ in range(self.config.epochs):
            for batch in self._batches(episode):
                losses = self.teammate_loss(batch).update(self.world_loss(batch))
                loss = sum(losses.values())
                self.optimizer.zero_grad()
                loss.backward()
                self.optimizer.step()
                for key, value in losses.items():
                    totals[key] = totals.get(key, 0.0) + value.item()
                steps += 1
        metrics = {f"loss/{key.removeprefix('loss_')}": total / steps for key, total in totals.items()}
        metrics.update({"data/transitions": float(len(self.buffer)), "data/updates": float(steps)})
        return metrics

    def evaluate(self, transitions: TensorDictBase) -> dict[str, float]:
        """Model metrics on held-out transitions (see ``model_metrics``)."""
        return model_metrics(self.teammate_model, self.world_model, transitions)

    def state_dict(self) -> dict:
        """Everything that moves, the buffer's transitions included: resuming from
        it continues exactly where the learner stood."""
        stored = len(self.buffer)
        return {
            "teammate_model": self.teammate_model.state_dict(),
            "world_model": self.world_model.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "transitions": self.buffer[:stored].clone() if stored else None,  # a copy: a view would save all the storage
            "generator": self.generator.get_state(),
            "episodes": self.episodes,
        }

    def load_state_dict(self, state: dict) -> None:
        self.teammate_model.load_state_dict(state["teammate_model"])
        self.world_model.load_state_dict(state["world_model"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.buffer.empty()
        if state["transitions"] is not None:
            self.buffer.extend(state["transitions"])
        self.generator.set_state(state["generator"])
        self.episodes = int(state["episodes"])
