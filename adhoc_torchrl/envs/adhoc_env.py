"""The world as the ad hoc agent sees it: it plays predator 0, a team plays the rest."""
from __future__ import annotations

from typing import Mapping

import torch
from tensordict import TensorDictBase
from torchrl.data import Categorical

from adhoc_torchrl.envs.registry import make_team
from adhoc_torchrl.envs.teams import TeamPolicy
from adhoc_torchrl.envs.torus import NUM_MOVES
from adhoc_torchrl.envs.pursuit_env import PursuitEnv
from adhoc_torchrl.envs.rules import NUM_PREDATORS

TEAMMATES = NUM_PREDATORS - 1


class AdHocEnv(PursuitEnv):
    """``PursuitEnv`` whose action is predator 0's alone (``"action"``, [B]).

    The teammates' actions come from ``team`` (a name, with ``team_options`` as
    ``make_team`` takes them, or a ``TeamPolicy``) on the same state and generator,
    and are reported on every step as ``("next", "teammate_action")`` ([B, 3],
    predators 1..3): the actions the ad hoc agent observed its teammates take on
    that transition (zeros after a reset, where no transition led in).
    """

    def __init__(self, team: str | TeamPolicy = "greedy", team_options: Mapping | None = None, **world_kwargs):
        self.set_team(team, team_options)
        super().__init__(**world_kwargs)

    def set_team(self, team: str | TeamPolicy, team_options: Mapping | None = None) -> None:
        """Replace the teammates (a team switch: the next step is the new team's)."""
        self.team_name = team if isinstance(team, str) else getattr(team, "__name__", "custom")
        self.team = make_team(team, **(team_options or {})) if isinstance(team, str) else team

    def current_team(self, positions: torch.Tensor, size: int, generator: torch.Generator | None = None) -> torch.Tensor:
        """The team playing now, as a ``TeamPolicy`` that follows ``set_team``."""
        return self.team(positions, size, generator)

    def _make_specs(self) -> None:
        super()._make_specs()
        shape = self.batch_size
        self.observation_spec["teammate_action"] = Categorical(
            NUM_MOVES, (*shape, TEAMMATES), dtype=torch.long, device=self.device
        )
        self.state_spec = self.observation_spec.clone()
        self.action_spec = Categorical(NUM_MOVES, shape, dtype=torch.long, device=self.device)

    def _reset(self, tensordict: TensorDictBase | None, **kwargs) -> TensorDictBase:
        out = super()._reset(tensordict, **kwargs)
        out.set("teammate_action", torch.zeros((*out.batch_size, TEAMMATES), dtype=torch.long, device=self.device))
        return out

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        positions = tensordict.get("positions")
        team_actions = self.team(positions, self.size, self.rng)  # [B, 4]
        joint = torch.cat((tensordict.get("action").view(-1, 1), team_actions[:, 1:]), dim=-1)
        out = super()._step(tensordict.copy().set(("agents", "action"), joint))
        out.set("teammate_action", team_actions[:, 1:])
        return out
