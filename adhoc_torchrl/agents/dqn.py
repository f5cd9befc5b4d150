"""The model-free baseline of thesis §5.3: Deep Q-Networks, built from TorchRL's own parts.

Predator 0's observation is its own view, ``features.own_features`` (signed toroidal
offsets to the prey and to its three teammates, nearest first), divided by
half the world size so it lies in [-1, 1]. It knows nothing of the team or
the task beyond the reward.

- Q network: ``torchrl.modules.MLP`` in a ``QValueActor`` (greedy ``"action"``,
  used for evaluation);
- exploration: ``EGreedyModule`` after the actor, epsilon annealed linearly per
  environment step from ``eps_init`` to ``eps_end`` over ``eps_steps``;
- loss: ``DQNLoss`` (target network, TD(0) value estimator with ``gamma``), Adam;
- target network: ``HardUpdate`` every ``target_update`` gradient steps, or
  ``SoftUpdate`` with ``tau`` (``target_update: soft``);
- replay: ``TensorDictReplayBuffer`` on ``LazyTensorStorage``, sampling with the
  agent's own generator.

TorchRL's modules draw from torch's global RNG (the initial weights, the
epsilon-greedy choices); the agent swaps its own stream, ``GlobalStream``, in
around those draws, so its numbers depend on its seed alone and the caller's
global RNG is left as it was.

It learns through the protocol loop: after each training episode its
transitions enter the buffer and it takes ``updates_per_step`` gradient steps
per environment step of that episode (none before ``learning_starts``
transitions are stored), then epsilon moves on by that episode's steps.
"""
from __future__ import annotations

from contextlib import contextmanager
from dataclasses import asdict
from typing import Any, Iterator

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule, TensorDictModuleBase, TensorDictSequential
from torch import nn
from torchrl.data import Categorical, LazyTensorStorage, TensorDictReplayBuffer
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import MLP, EGreedyModule, QValueActor
from torchrl.objectives import DQNLoss, HardUpdate, SoftUpdate
from torchrl.objectives.utils import ValueEstimators

from adhoc_torchrl.agents.base import Agent
from adhoc_torchrl.envs.adhoc_env import AdHocEnv
from adhoc_torchrl.learning.buffer import rollout_transitions
from adhoc_torchrl.learning.features import TEAMMATE_FEATURES, own_features
from adhoc_torchrl.envs.torus import NUM_MOVES
from adhoc_torchrl.seeding import stream, stream_seed
from adhoc_torchrl.agents.config import DQNConfig

# What the buffer keeps of a transition: all DQNLoss reads.
DQN_KEYS = ("positions", "action", ("next", "positions"), ("next", "reward"), ("next", "terminated"), ("next", "done"))


class Observation(nn.Module):
    """``positions`` [..., 5, 2] -> predator 0's features [..., 8], scaled into [-1, 1]."""

    def __init__(self, size: int):
        super().__init__()
        self.size = int(size)
        self.scale = float(max(self.size // 2, 1))

    def forward(self, positions: torch.Tensor) -> torch.Tensor:
        return own_features(positions, self.size) / self.scale


class GlobalStream:
    """A stream of its own for code that draws from torch's global RNG: the global
    generators (the CPU's, and ``device``'s where it is a GPU) hold this stream's state
    inside ``active()`` and their own outside it."""

    def __init__(self, seed: int, device: torch.device | str = "cpu"):
        self.device = torch.device(device)
        self.cuda = self.device.type == "cuda"
        self.state = {"cpu": torch.Generator().manual_seed(seed).get_state()}
        if self.cuda:
            self.state["cuda"] = torch.Generator(device=self.device).manual_seed(seed).get_state()

    @contextmanager
    def active(self) -> Iterator[None]:
        outside = torch.get_rng_state(), torch.cuda.get_rng_state(self.device) if self.cuda else None
        torch.set_rng_state(self.state["cpu"])
        if self.cuda:
            torch.cuda.set_rng_state(self.state["cuda"], self.device)
        try:
            yield
        finally:
            self.state = {"cpu": torch.get_rng_state()}
            torch.set_rng_state(outside[0])
            if self.cuda:
                self.state["cuda"] = torch.cuda.get_rng_state(self.device)
                torch.cuda.set_rng_state(outside[1], self.device)


class Acting(TensorDictModuleBase):
    """Runs ``module`` for acting only: no autograd graph, a fixed exploration type,
    its global-RNG draws from ``rng``."""

    def __init__(self, module: TensorDictModuleBase, exploration: ExplorationType, rng: GlobalStream):
        super().__init__()
        self.module, self.exploration, self.rng = module, exploration, rng
        self.in_keys, self.out_keys = list(module.in_keys), list(module.out_keys)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        with torch.no_grad(), set_exploration_type(self.exploration), self.rng.active():
            return self.module(tensordict)


def make_q_actor(size: int, hidden: int, layers: int) -> QValueActor:
    """``"positions"`` -> ``"action_value"`` [B, 4] -> greedy ``"action"`` [B] (categorical)."""
    observe = TensorDictModule(Observation(size), in_keys=["positions"], out_keys=["observation"])
    mlp = MLP(in_features=TEAMMATE_FEATURES, out_features=NUM_MOVES, num_cells=[hidden] * layers, activation_class=nn.ReLU)
    q_values = TensorDictModule(mlp, in_keys=["observation"], out_keys=["action_value"])
    return QValueActor(TensorDictSequential(observe, q_values), spec=Categorical(NUM_MOVES))


class DQNAgent(Agent):
    """DQN in the ad hoc slot (see the module docstring): weights and epsilon-greedy
    draws from ``rng``, replay sampling from ``generator``."""

    learns = True

    def __init__(self, size: int, config: DQNConfig, generator: torch.Generator, rng: GlobalStream,
                 device: torch.device | str = "cpu"):
        self.config = config
        self.generator = generator
        self.rng = rng
        with rng.active():
            self.actor = make_q_actor(size, config.hidden, config.layers).to(device)
        spec = Categorical(NUM_MOVES, device=device)
        self.egreedy = EGreedyModule(
            spec,
            eps_init=float(config.eps_init),
            eps_end=float(config.eps_end),
            annealing_num_steps=config.eps_steps,
            device=device,
        )
        self.policy = Acting(self.actor, ExplorationType.DETERMINISTIC, rng)
        self.explore = Acting(TensorDictSequential(self.actor, self.egreedy), ExplorationType.RANDOM, rng)
        self.loss = DQNLoss(
            self.actor,
            loss_function=config.loss_function,
            delay_value=True,
            double_dqn=config.double_dqn,
            action_space=spec,
        )
        self.loss.make_value_estimator(ValueEstimators.TD0, gamma=config.gamma)
        if config.target_update == "soft":
            self.updater = SoftUpdate(self.loss, tau=config.tau)
        else:
            self.updater = HardUpdate(self.loss, value_network_update_interval=int(config.target_update))
        self.optimizer = torch.optim.Adam(self.loss.parameters(), lr=config.lr)
        self.buffer = TensorDictReplayBuffer(
            storage=LazyTensorStorage(config.capacity, device=device), batch_size=config.batch_size, generator=generator
        )
        self.env_steps = 0
        self.updates = 0
        self.owed = 0.0  # fractional gradient steps carried to the next episode

    def learn(self, rollout: TensorDictBase) -> dict[str, float]:
        """Store the episode, take the gradient steps it pays for, anneal epsilon."""
        episode = rollout_transitions(rollout).select(*DQN_KEYS)
        steps = episode.shape[0]
        epsilon = float(self.egreedy.eps)  # the epsilon this episode was played with
        self.buffer.extend(episode)
        self.env_steps += steps
        self.egreedy.step(steps)
        losses = []
        if len(self.buffer) >= self.config.learning_starts:
            self.owed += self.config.updates_per_step * steps
            count = int(self.owed)
            self.owed -= count
            for _ in range(count):
                batch = self.buffer.sample()
                loss = self.loss(batch)["loss"]
                self.optimizer.zero_grad()
                loss.backward()
                self.optimizer.step()
                self.updater.step()
                losses.append(loss.detach())
        self.updates += len(losses)
        metrics = {
            "train/epsilon": epsilon,
            "data/transitions": float(len(self.buffer)),
            "data/updates": float(self.updates),
        }
        if losses:
            metrics["loss/q"] = torch.stack(losses).mean().item()
        return metrics

    def state_dict(self) -> dict[str, Any]:
        """Everything that moves: Q and target networks (in the loss), Adam, epsilon,
        the updater's counter, the buffer's transitions and write cursor, both
        streams and the counters."""
        stored = len(self.buffer)
        return {
            "config": asdict(self.config),
            "loss": self.loss.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "egreedy": self.egreedy.state_dict(),
            "updater_counter": getattr(self.updater, "counter", None),
            "transitions": self.buffer[:stored].clone() if stored else None,  # a copy: a view would save all the storage
            "writer": self.buffer.writer.state_dict(),
            "generator": self.generator.get_state(),
            **self.random_state(),
            "env_steps": self.env_steps,
            "updates": self.updates,
            "owed": self.owed,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.loss.load_state_dict(state["loss"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.egreedy.load_state_dict(state["egreedy"])
        if state["updater_counter"] is not None:
            self.updater.counter = int(state["updater_counter"])
        self.buffer.empty()
        if state["transitions"] is not None:
            self.buffer.extend(state["transitions"])
        self.buffer.writer.load_state_dict(state["writer"])
        self.generator.set_state(state["generator"])
        self.set_random_state(state)
        self.env_steps = int(state["env_steps"])
        self.updates = int(state["updates"])
        self.owed = float(state["owed"])

    def random_state(self) -> dict[str, Any]:
        """The stream its acting draws from (epsilon-greedy; the greedy policy draws nothing)."""
        return {"rng": dict(self.rng.state)}

    def set_random_state(self, state: dict[str, Any]) -> None:
        self.rng.state = dict(state["rng"])


def build_dqn(cfg, env: AdHocEnv) -> DQNAgent:
    """The ``agent=dqn`` builder: weights and exploration from the run seed's ``dqn``
    stream, buffer sampling from its ``dqn_buffer`` stream."""
    config = DQNConfig.from_section(cfg.agent, "agent")
    generator = stream(cfg.seed, "dqn_buffer", env.device)
    return DQNAgent(env.size, config, generator, GlobalStream(stream_seed(cfg.seed, "dqn"), env.device), env.device)
