"""What a planner plans over: a batched generative model of the ad hoc agent's MDP.

The search only ever calls ``Simulator.step``; whether the step comes from the
true rules or from learned networks is the simulator's business. The pursuit
simulators are a composition of two parts, so the planning agents share
everything but the parts they learn:

- a *teammate sampler* ``(positions[B, 5, 2], generator) -> actions[B, 3]``
  (predators 1..3), and
- *dynamics* ``(positions[B, 5, 2], joint_action[B, 4], generator) ->
  (next_positions[B, 5, 2], captured[B])``.

The reward is the task's: -1 for a step that does not capture, 0 for the one
that does. With learned dynamics "captured" is the world model's own
prediction, so the ``mcts`` and ``mcts_true_team`` agents never read the true rules
or reward.

The learned parts run compiled where they can (``fused_step``: on CPU tensors,
where numba is installed), with the same outputs as the models' torch methods,
which serve on other devices and as the reference (``fused=False``).
"""
from __future__ import annotations

from functools import partial
from typing import Callable

import torch

from adhoc_torchrl.envs.teams import TeamPolicy
from adhoc_torchrl.envs.torus import NUM_MOVES
from adhoc_torchrl.envs.rules import check_size, transition
from adhoc_torchrl.planning.fused_step import fused_dynamics, fused_teammates
from adhoc_torchrl.planning.types import Simulator

TeammateSampler = Callable[[torch.Tensor, "torch.Generator | None"], torch.Tensor]
Dynamics = Callable[[torch.Tensor, torch.Tensor, "torch.Generator | None"], tuple[torch.Tensor, torch.Tensor]]


class PursuitSimulator:
    """Pursuit as seen by predator 0: teammates sampled, then one step of ``dynamics``."""

    num_actions = NUM_MOVES

    def __init__(self, teammates: TeammateSampler, dynamics: Dynamics):
        self.teammates = teammates
        self.dynamics = dynamics

    def step(
        self, states: torch.Tensor, actions: torch.Tensor, generator: torch.Generator | None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        joint = torch.cat((actions.view(-1, 1), self.teammates(states, generator)), dim=-1)  # [B, 4]
        next_states, captured = self.dynamics(states, joint, generator)
        return next_states, captured.to(torch.float32) - 1.0, captured


def _team_teammates(team: TeamPolicy, size: int, positions: torch.Tensor, generator) -> torch.Tensor:
    return team(positions, size, generator)[:, 1:]


def _true_dynamics(size: int, prey_can_stay: bool, positions, joint, generator):
    return transition(positions, joint, size, generator, prey_can_stay)


def true_teammates(team: TeamPolicy, size: int) -> TeammateSampler:
    """The hand-coded team's own rule for predators 1..3."""
    return partial(_team_teammates, team, check_size(size))


def _team_own_move(team: TeamPolicy, size: int, positions: torch.Tensor, generator) -> torch.Tensor:
    return team(positions, size, generator)[:, 0]


def team_rollout(team: TeamPolicy, size: int):
    """A rollout policy: predator 0 plays the team's own rule (``(positions, generator) -> [B]``)."""
    return partial(_team_own_move, team, check_size(size))


def true_dynamics(size: int, prey_can_stay: bool = True) -> Dynamics:
    """The world's rules (``world.transition``)."""
    return partial(_true_dynamics, check_size(size), bool(prey_can_stay))


def plastic_simulator(team: TeamPolicy, size: int, prey_can_stay: bool = True) -> PursuitSimulator:
    """PLASTIC-Model: true dynamics and the true teammate policy."""
    return PursuitSimulator(true_teammates(team, size), true_dynamics(size, prey_can_stay))


def learned_teammates(teammate_model, fused: bool = True) -> TeammateSampler:
    """A learned ``TeammateModel``'s sampler: compiled where ``fused`` and possible, else
    its ``sample_actions``."""
    return fused_teammates(teammate_model) if fused else teammate_model.sample_actions


class TrueTeam:
    """The true team behind a teammate model's two samplers, for the agents told the team:
    ``sample_actions`` (predators 1..3, ``true_teammates``) and ``sample_as_team``
    (predator 0 as the team would move it, ``team_rollout``)."""

    def __init__(self, team: TeamPolicy, size: int):
        self.sample_actions = true_teammates(team, size)
        self.sample_as_team = team_rollout(team, size)


def plastic_nn_simulator(
    teammate_model, size: int, prey_can_stay: bool = True, fused: bool = True
) -> PursuitSimulator:
    """PLASTIC-Model(NN): true dynamics, teammates sampled from a learned ``TeammateModel``."""
    return PursuitSimulator(learned_teammates(teammate_model, fused), true_dynamics(size, prey_can_stay))


def learned_simulator(world_model, teammate_model, fused: bool = True) -> PursuitSimulator:
    """A learned ``WorldModel`` (or ``CategoricalWorldModel``) with a ``TeammateModel``
    (the thesis's agent), a library of them, or a ``TrueTeam`` (the agent told the team):
    nothing of the true rules or reward. ``fused``: the models' compiled step where
    possible; else their torch methods ``sample_actions`` and ``sample_next``."""
    dynamics = fused_dynamics(world_model) if fused else world_model.sample_next
    return PursuitSimulator(learned_teammates(teammate_model, fused), dynamics)


class Counted:
    """``simulator`` counting the states it steps: a planner's cost in simulated steps."""

    def __init__(self, simulator: Simulator):
        self.simulator, self.num_actions, self.steps = simulator, simulator.num_actions, 0

    def step(self, states: torch.Tensor, actions: torch.Tensor, generator: torch.Generator | None):
        self.steps += states.shape[0]
        return self.simulator.step(states, actions, generator)
