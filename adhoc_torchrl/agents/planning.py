"""The planning agents: UCT over the true rules and team (``plastic``), over the true
rules and a learned teammate model (``plastic_nn``), over a learned world model and
the true team (``mcts_true_team``), over learned world and teammate models
(``mcts``, the thesis's agent), or over a learned world model and a library of
learned teammate models (``mcts_library``)."""
from __future__ import annotations

import logging
from typing import Any

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from adhoc_torchrl.agents.base import AdHocAgent, PlannedModels
from adhoc_torchrl.envs.adhoc_env import AdHocEnv
from adhoc_torchrl.envs.teams import TeamPolicy
from adhoc_torchrl.learning.buffer import rollout_transitions
from adhoc_torchrl.learning.config import LearnerConfig, LibraryConfig
from adhoc_torchrl.learning.learner import OnlineLearner, initial_models
from adhoc_torchrl.learning.library import TeammateLibrary
from adhoc_torchrl.learning.metrics import teammate_metrics
from adhoc_torchrl.learning.precision import planner_models, resolved_precision
from adhoc_torchrl.learning.value import ValueLearner
from adhoc_torchrl.planning.policy import MCTSPolicy
from adhoc_torchrl.planning.simulators import (
    TrueTeam, learned_simulator, plastic_nn_simulator, plastic_simulator, team_rollout,
)
from adhoc_torchrl.planning.types import PlannerConfig, RolloutPolicy, Simulator
from adhoc_torchrl.seeding import stream

log = logging.getLogger(__name__)


class LearningAgent(AdHocAgent):
    """A planner over models that ``learner`` updates after every training episode."""

    learns = True

    def __init__(self, policy: TensorDictModuleBase, generator: torch.Generator, learner: OnlineLearner, epsilon: float,
                 planned: PlannedModels, value: ValueLearner | None = None):
        super().__init__(policy, generator, epsilon)
        self.learner = learner
        self.planned = planned
        self.value = value  # the planner's leaf value (planner.value_weight > 0), learned beside the models

    def planned_models(self) -> PlannedModels:
        return self.planned

    def learn(self, rollout: TensorDictBase) -> dict[str, float]:
        """Score the models on the new episode before learning from it (held out), then learn."""
        episode = rollout_transitions(rollout)
        held_out = self.held_out(episode)
        return {**{f"heldout/{k}": v for k, v in held_out.items()}, **self.update(episode)}

    def held_out(self, episode: TensorDictBase) -> dict[str, float]:
        return self.learner.evaluate(episode)

    def update(self, episode: TensorDictBase) -> dict[str, float]:
        return {**self.learner.learn(episode), **self.learn_value(episode)}

    def learn_value(self, episode: TensorDictBase) -> dict[str, float]:
        return {} if self.value is None else self.value.learn(episode)

    def state_dict(self) -> dict[str, Any]:
        value = {} if self.value is None else {"value": self.value.state_dict()}
        return {**super().state_dict(), "learner": self.learner.state_dict(), **value}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if self.value is not None and "value" not in state:
            raise ValueError("the saved agent learned no value (its run had planner.value_weight=0): "
                             "a planner.value_weight > 0 cannot go on from it")
        super().load_state_dict(state)
        self.learner.load_state_dict(state["learner"])
        if self.value is not None:
            self.value.load_state_dict(state["value"])


class LibraryAgent(LearningAgent):
    """A planner over the learned world model and the library's most believed teammate
    model; after each training episode the library updates its belief and assigns the
    episode (``TeammateLibrary.observe``), and the world model learns from it."""

    def __init__(self, policy, generator, learner: OnlineLearner, library: TeammateLibrary, epsilon: float, world,
                 value: ValueLearner | None = None):
        super().__init__(policy, generator, learner, epsilon, PlannedModels(world=world), value)
        self.library = library

    def planned_models(self) -> PlannedModels:
        # the most believed model, which the planner samples from until the library next moves
        return PlannedModels(self.library.current.planner_model, self.planned.world)

    def held_out(self, episode: TensorDictBase) -> dict[str, float]:
        # the teammate scores are the planning model's, before the library moves
        return {**teammate_metrics(self.library.current.model, episode), **self.learner.evaluate(episode)}

    def update(self, episode: TensorDictBase) -> dict[str, float]:
        return {**self.library.observe(episode), **self.learner.learn(episode), **self.learn_value(episode)}

    def state_dict(self) -> dict[str, Any]:
        return {**super().state_dict(), "library": self.library.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        self.library.load_state_dict(state["library"])


def planner(cfg, simulator: Simulator, generator: torch.Generator, team_rollout: RolloutPolicy,
            value: ValueLearner | None = None) -> MCTSPolicy:
    """``MCTSPolicy`` with the ``planner`` settings, on the agent's stream; ``team_rollout``
    is the team's way as the agent knows it, for ``planner.rollout=team``; ``value`` the
    learned leaf value of ``planner.value_weight``, where the agent learns one."""
    config = PlannerConfig.from_section(cfg.planner, "planner")
    if config.value_weight > 0 and value is None:
        log.info(f"planner.value_weight={config.value_weight}: {cfg.agent.name} learns nothing, so its playouts roll "
                 f"out only (planner.rollout={config.rollout})")
    leaf_value = None if value is None else value.model.leaf_value
    return MCTSPolicy(simulator, config, team_rollout, leaf_value=leaf_value, generator=generator)


def leaf_value_learner(cfg, env: AdHocEnv) -> ValueLearner | None:
    """The learned leaf value where ``planner.value_weight`` > 0 (horizon ``planner.depth``,
    the learner's width, step size, batch and capacity), or None."""
    if cfg.planner.value_weight == 0:
        return None
    return ValueLearner.of_learner(env.size, LearnerConfig.from_section(cfg.learner, "learner"), int(cfg.planner.depth),
                                   int(cfg.seed), env.device)


def networks_precision(cfg, env: AdHocEnv) -> str:
    """The precision the search runs the learned networks in (``planner.precision``
    resolved for the env's device), said in the run's log."""
    precision = resolved_precision(cfg.planner.precision, env.device)
    chosen = f" (planner.precision={cfg.planner.precision})" if precision != cfg.planner.precision else ""
    log.info(f"the planner's networks compute in {precision}{chosen}")
    return precision


def build_plastic(cfg, env: AdHocEnv) -> AdHocAgent:
    generator = stream(cfg.seed, "agent", env.device)
    # the team playing now, also after a team switch: plastic is told the true team
    simulator = plastic_simulator(env.current_team, env.size, env.prey_can_stay)
    return AdHocAgent(planner(cfg, simulator, generator, team_rollout(env.current_team, env.size)), generator)


def _learning_planner(cfg, env: AdHocEnv, simulator_of, team: TeamPolicy | None = None,
                      plans_with_world: bool = True) -> LearningAgent:
    """A planner over ``simulator_of(world, teammates)``, its models learned online.
    Without ``team`` it learns a teammate model beside the world model; told the true
    ``team``, it learns the world model alone and its teammates are that team's rule
    (``TrueTeam``), for the search and for ``planner.rollout=team`` alike.
    ``plans_with_world``: whether the simulator steps the learned world model (False
    where it steps the true rules instead, as ``plastic_nn``'s does)."""
    generator = stream(cfg.seed, "agent", env.device)
    learner = OnlineLearner(env.size, LearnerConfig.from_section(cfg.learner, "learner"), seed=int(cfg.seed),
                            learn_teammates=team is None, device=env.device)
    # the search runs the learner's models, or copies of them in planner.precision
    precision = networks_precision(cfg, env)
    if team is None:
        world, teammates = planner_models(precision, learner.world_model, learner.teammate_model)
    else:
        (world,), teammates = planner_models(precision, learner.world_model), TrueTeam(team, env.size)
    value = leaf_value_learner(cfg, env)
    policy = planner(cfg, simulator_of(world, teammates), generator, teammates.sample_as_team, value)
    planned = PlannedModels(teammates if team is None else None, world if plans_with_world else None)
    return LearningAgent(policy, generator, learner, float(cfg.train.epsilon), planned, value)


def build_plastic_nn(cfg, env: AdHocEnv) -> LearningAgent:
    return _learning_planner(cfg, env, lambda world, teammates: plastic_nn_simulator(teammates, env.size, env.prey_can_stay),
                             plans_with_world=False)


def build_mcts(cfg, env: AdHocEnv) -> LearningAgent:
    return _learning_planner(cfg, env, learned_simulator)


def build_mcts_true_team(cfg, env: AdHocEnv) -> LearningAgent:
    # the team playing now, also after a team switch, as plastic is told it
    return _learning_planner(cfg, env, learned_simulator, team=env.current_team)


def build_mcts_library(cfg, env: AdHocEnv) -> LibraryAgent:
    generator = stream(cfg.seed, "agent", env.device)
    config = LearnerConfig.from_section(cfg.learner, "learner")
    seed = int(cfg.seed)
    learner = OnlineLearner(env.size, config, seed=seed, learn_teammates=False, device=env.device)
    first, _ = initial_models(env.size, config, seed)  # mcts's teammate model, as it starts
    first = first.to(env.device)
    precision = networks_precision(cfg, env)
    library = TeammateLibrary(
        first, stream(seed, "learner_batches"), config, LibraryConfig.from_section(cfg.agent, "agent"),
        precision, stream(seed, "library"),
    )
    (world,) = planner_models(precision, learner.world_model)
    value = leaf_value_learner(cfg, env)
    policy = planner(cfg, learned_simulator(world, library), generator, library.sample_as_team, value)
    return LibraryAgent(policy, generator, learner, library, float(cfg.train.epsilon), world, value)
