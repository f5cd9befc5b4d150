"""The ad hoc agents: what the protocol drives in predator 0's slot.

An ``AdHocAgent`` has a ``policy`` (greedy: used for evaluation), an ``explore``
policy (used in training episodes) and ``learn``, called after each training
episode. ``AGENTS`` maps each ``agent=`` name to a builder ``(cfg, env) -> agent``.
"""
from __future__ import annotations

from typing import Any, Callable

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from adhoc_torchrl.adhoc_env import AdHocEnv
from adhoc_torchrl.buffer import rollout_transitions
from adhoc_torchrl.dqn import build_dqn
from adhoc_torchrl.learner import LearnerConfig, OnlineLearner
from adhoc_torchrl.mcts_policy import MCTSPolicy
from adhoc_torchrl.search import RolloutPolicy
from adhoc_torchrl.simulator import Simulator, learned_simulator, plastic_nn_simulator, plastic_simulator, team_rollout
from adhoc_torchrl.teams import TeamPolicy
from adhoc_torchrl.torus import NUM_MOVES


class RandomPolicy(TensorDictModuleBase):
    """Uniform over the four moves, from its own generator."""

    in_keys = ["positions"]
    out_keys = ["action"]

    def __init__(self, generator: torch.Generator):
        super().__init__()
        self.generator = generator

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = torch.randint(NUM_MOVES, tensordict.batch_size, generator=self.generator, device=tensordict.device)
        return tensordict.set("action", action)


class HandCodedPolicy(TensorDictModuleBase):
    """Plays the team's own rule in the ad hoc slot: the all-hand-coded team baseline."""

    in_keys = ["positions"]
    out_keys = ["action"]

    def __init__(self, team: TeamPolicy, size: int, generator: torch.Generator):
        super().__init__()
        self.team, self.size, self.generator = team, size, generator

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        actions = self.team(tensordict["positions"], self.size, self.generator)
        return tensordict.set("action", actions[:, 0])


class EpsilonGreedy(TensorDictModuleBase):
    """With probability ``epsilon`` a uniformly random move, else ``policy``'s.

    The policy only sees the entries that exploit, so a planner spends no time
    on the moves exploration throws away.
    """

    in_keys = ["positions"]
    out_keys = ["action"]

    def __init__(self, policy: TensorDictModuleBase, epsilon: float, generator: torch.Generator):
        super().__init__()
        if not 0.0 <= epsilon <= 1.0:
            raise ValueError(f"epsilon={epsilon} is invalid: must lie in [0, 1]")
        self.policy, self.epsilon, self.generator = policy, float(epsilon), generator

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        batch = tensordict.batch_size
        device = tensordict.device
        explore = torch.rand(batch, generator=self.generator, device=device) < self.epsilon
        action = torch.randint(NUM_MOVES, batch, generator=self.generator, device=device)
        exploit = ~explore
        if exploit.any():
            action[exploit] = self.policy(tensordict[exploit].exclude("action"))["action"]
        return tensordict.set("action", action)


class AdHocAgent:
    """An agent that learns nothing: ``policy`` is all it is."""

    learns = False

    def __init__(self, policy: TensorDictModuleBase, generator: torch.Generator, epsilon: float = 0.0):
        self.policy = policy
        self.generator = generator
        self.explore = EpsilonGreedy(policy, epsilon, generator)

    def learn(self, rollout: TensorDictBase) -> dict[str, float]:
        """Update from one finished training episode; returns metrics to log."""
        return {}

    def state_dict(self) -> dict[str, Any]:
        return {"generator": self.generator.get_state()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.generator.set_state(state["generator"])


def agent_generator(cfg, env: AdHocEnv) -> torch.Generator:
    """The agent's own random stream, split from the run seed."""
    return torch.Generator(device=env.device).manual_seed(int(cfg.seed) * 1_000_003 + 17)


def _random(cfg, env: AdHocEnv) -> AdHocAgent:
    generator = agent_generator(cfg, env)
    return AdHocAgent(RandomPolicy(generator), generator)


def _handcoded(cfg, env: AdHocEnv) -> AdHocAgent:
    generator = agent_generator(cfg, env)
    return AdHocAgent(HandCodedPolicy(env.team, env.size, generator), generator)


class LearningAgent(AdHocAgent):
    """A planner over models that ``learner`` updates after every training episode."""

    learns = True

    def __init__(self, policy: TensorDictModuleBase, generator: torch.Generator, learner: OnlineLearner, epsilon: float):
        super().__init__(policy, generator, epsilon)
        self.learner = learner

    def learn(self, rollout: TensorDictBase) -> dict[str, float]:
        """Score the models on the new episode before learning from it (held out), then learn."""
        episode = rollout_transitions(rollout)
        held_out = self.learner.evaluate(episode)
        return {**{f"heldout/{k}": v for k, v in held_out.items()}, **self.learner.learn(episode)}

    def state_dict(self) -> dict[str, Any]:
        return {**super().state_dict(), "learner": self.learner.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        self.learner.load_state_dict(state["learner"])


def _planner(cfg, simulator: Simulator, generator: torch.Generator, team_rollout: RolloutPolicy) -> MCTSPolicy:
    """``MCTSPolicy`` with the ``planner`` settings, on the agent's stream. ``planner.rollout``
    picks the rollout moves: uniformly random (the thesis) or the team's way, as the
    agent knows it (``team_rollout``)."""
    settings = dict(cfg.planner)
    rollout = settings.pop("rollout")
    return MCTSPolicy(simulator, generator=generator, rollout_policy=team_rollout if rollout == "team" else None, **settings)


def _plastic(cfg, env: AdHocEnv) -> AdHocAgent:
    generator = agent_generator(cfg, env)
    simulator = plastic_simulator(env.team, env.size, env.prey_can_stay)
    return AdHocAgent(_planner(cfg, simulator, generator, team_rollout(env.team, env.size)), generator)


def _learning_planner(cfg, env: AdHocEnv, simulator_of) -> LearningAgent:
    generator = agent_generator(cfg, env)
    learner = OnlineLearner(env.size, LearnerConfig(**cfg.learner), seed=int(cfg.seed))
    policy = _planner(cfg, simulator_of(learner), generator, learner.teammate_model.sample_as_team)
    return LearningAgent(policy, generator, learner, float(cfg.train.epsilon))


def _plastic_nn(cfg, env: AdHocEnv) -> LearningAgent:
    return _learning_planner(cfg, env, lambda l: plastic_nn_simulator(l.teammate_model, env.size, env.prey_can_stay))


def _mcts(cfg, env: AdHocEnv) -> LearningAgent:
    return _learning_planner(cfg, env, lambda l: learned_simulator(l.world_model, l.teammate_model))


AgentBuilder = Callable[[Any, AdHocEnv], AdHocAgent]

AGENTS: dict[str, AgentBuilder] = {
    "random": _random,
    "handcoded": _handcoded,
    "plastic": _plastic,
    "plastic_nn": _plastic_nn,
    "mcts": _mcts,
    "dqn": build_dqn,
}


def make_agent(cfg, env: AdHocEnv) -> AdHocAgent:
    name = cfg.agent.name
    if name not in AGENTS:
        raise ValueError(f"agent={name!r} is unknown: choose one of {', '.join(AGENTS)}")
    return AGENTS[name](cfg, env)
