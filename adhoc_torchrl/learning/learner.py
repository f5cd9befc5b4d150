"""The ad hoc agent's online learning of its two models (thesis §5.3).

After each episode its transitions go into the replay buffer and the models
take ``epochs`` passes of Adam over the buffer (``data="buffer"``, docs/learning.md)
or over that episode alone (``data="episode"``, the thesis text's variant), at
``set_learning_rate``'s step size.
"""
from __future__ import annotations

from typing import Iterable, Iterator, Sequence

import torch
from tensordict import TensorDictBase
from torchrl.data import TensorDictReplayBuffer
from torchrl.objectives import LossModule

from adhoc_torchrl.learning.buffer import buffer_contents, make_transition_buffer, restore_buffer, rollout_transitions
from adhoc_torchrl.learning.losses import TeammateLoss, make_world_model_loss
from adhoc_torchrl.learning.metrics import teammate_metrics, world_metrics
from adhoc_torchrl.learning.config import LearnerConfig
from adhoc_torchrl.learning.teammate_model import TeammateModel
from adhoc_torchrl.learning.world_models import CategoricalWorldModel, WorldModel, make_world_model
from adhoc_torchrl.envs.rules import check_size
from adhoc_torchrl.seeding import stream, stream_seed


def epoch_batches(
    config: LearnerConfig, buffer: TensorDictReplayBuffer, episode: TensorDictBase, generator: torch.Generator
) -> Iterator[TensorDictBase]:
    """One pass over the data ``config.data`` names: the buffer (shuffled by its own
    sampler) or the new episode alone (shuffled with ``generator``)."""
    if config.data == "buffer":
        yield from buffer
        return
    order = torch.randperm(episode.shape[0], generator=generator)
    for start in range(0, episode.shape[0], config.batch_size):
        yield episode[order[start : start + config.batch_size]]


def fit(
    losses: Sequence[LossModule], optimizer: torch.optim.Optimizer, epochs: Iterable[Iterable[TensorDictBase]]
) -> dict[str, float]:
    """Adam steps on the summed ``losses``, one per batch of each epoch: -> the mean of
    each loss over the steps (``loss/<name>``) and ``data/updates``."""
    totals: dict[str, float] = {}
    steps = 0
    for batches in epochs:
        for batch in batches:
            values = losses[0](batch)
            for loss in losses[1:]:
                values.update(loss(batch))
            optimizer.zero_grad()
            sum(values.values()).backward()
            optimizer.step()
            for key, value in values.items():
                totals[key] = totals.get(key, 0.0) + value.item()
            steps += 1
    return {**{f"loss/{key.removeprefix('loss_')}": total / steps for key, total in totals.items()}, "data/updates": float(steps)}


def set_learning_rate(optimizer: torch.optim.Optimizer, config: LearnerConfig, episodes_before: int) -> None:
    """The step size of the updates after an episode, ``episodes_before`` episodes into a run:
    ``lr``, or with ``lr_decay`` h > 0, ``lr / (1 + episodes_before / h)``. Early updates keep
    ``lr``'s pace; late ones, over a buffer mostly of the agent's own exploration, fit it less
    tightly (docs/learning.md, "The learning rate")."""
    rate = config.lr if config.lr_decay == 0 else config.lr / (1 + episodes_before / config.lr_decay)
    for group in optimizer.param_groups:
        group["lr"] = rate


def initial_models(size: int, config: LearnerConfig, seed: int) -> tuple[TeammateModel, WorldModel | CategoricalWorldModel]:
    """The teammate and world models with their initial weights, from the run seed's
    ``learner_weights`` stream (the global RNG is left as it was)."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(stream_seed(seed, "learner_weights"))
        teammate_model = TeammateModel(size, config.hidden, config.teammate_model, config.teammate_inputs)
        world_model = make_world_model(config.world_model, size, config.hidden, config.world_inputs, config.prey_hidden)
    return teammate_model, world_model


class OnlineLearner:
    """The teammate and world models, their losses, one Adam, and the buffer.

    The two models share no parameters, so one Adam on the summed losses is
    the same as one Adam each. Everything random (initial weights, batch
    order) comes from the run seed's ``learner_weights`` and ``learner_batches``
    streams; the global RNG is left as it was.

    The models and the buffer live on ``device`` (the env's); the weights are drawn
    on the CPU, so they are the same on any device.

    With ``learn_teammates=False`` it learns the world model alone (the library
    agent keeps its teammate models itself; its world model starts as the others' do).
    """

    def __init__(self, size: int, config: LearnerConfig | None = None, seed: int = 0, learn_teammates: bool = True,
                 device: torch.device | str = "cpu"):
        self.size = check_size(size)
        self.config = config or LearnerConfig()
        teammate_model, self.world_model = (m.to(device) for m in initial_models(size, self.config, seed))
        self.teammate_model = teammate_model if learn_teammates else None
        self.teammate_loss = TeammateLoss(teammate_model) if learn_teammates else None
        self.world_loss = make_world_model_loss(self.world_model, self.config.capture_weight)
        self.losses = [loss for loss in (self.teammate_loss, self.world_loss) if loss is not None]
        params = [*(teammate_model.parameters() if learn_teammates else ()), *self.world_model.parameters()]
        self.optimizer = torch.optim.Adam(params, lr=self.config.lr)
        self.generator = stream(seed, "learner_batches")
        self.buffer = make_transition_buffer(self.config.capacity, self.config.batch_size, self.generator, device)
        self.episodes = 0

    def observe(self, rollout: TensorDictBase) -> dict[str, float]:
        """Learn from one finished episode (an ``AdHocEnv`` rollout): -> mean losses and counts."""
        return self.learn(rollout_transitions(rollout))

    def learn(self, episode: TensorDictBase) -> dict[str, float]:
        """Learn from one episode's transitions (``rollout_transitions`` layout)."""
        if episode.shape[0] == 0:
            raise ValueError("rollout holds no transitions: nothing to learn from")
        self.buffer.extend(episode)
        set_learning_rate(self.optimizer, self.config, self.episodes)
        self.episodes += 1
        epochs = (epoch_batches(self.config, self.buffer, episode, self.generator) for _ in range(self.config.epochs))
        return {**fit(self.losses, self.optimizer, epochs), "data/transitions": float(len(self.buffer))}

    def evaluate(self, transitions: TensorDictBase) -> dict[str, float]:
        """Model metrics on held-out transitions (``teammate_metrics``, ``world_metrics``)."""
        metrics = world_metrics(self.world_model, transitions)
        if self.teammate_model is not None:
            metrics = {**teammate_metrics(self.teammate_model, transitions), **metrics}
        return metrics

    def state_dict(self) -> dict:
        """Everything that moves, the buffer's transitions included: resuming from
        it continues exactly where the learner stood."""
        return {
            "teammate_model": None if self.teammate_model is None else self.teammate_model.state_dict(),
            "world_model": self.world_model.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "transitions": buffer_contents(self.buffer),
            "generator": self.generator.get_state(),
            "episodes": self.episodes,
        }

    def load_state_dict(self, state: dict) -> None:
        if self.teammate_model is not None:
            self.teammate_model.load_state_dict(state["teammate_model"])
        self.world_model.load_state_dict(state["world_model"])
        self.optimizer.load_state_dict(state["optimizer"])
        restore_buffer(self.buffer, state["transitions"])
        self.generator.set_state(state["generator"])
        self.episodes = int(state["episodes"])
