"""The teams by name (``team=``), their options, the noise any team may take, and
mixed teams, whose teammates follow different rules."""
from __future__ import annotations

from functools import partial
from typing import Sequence

import torch

from adhoc_torchrl.envs.options import team_keywords
from adhoc_torchrl.envs.probabilistic import greedy_probabilistic, probabilistic
from adhoc_torchrl.envs.teams import TeamPolicy, aware, greedy
from adhoc_torchrl.envs.torus import NUM_MOVES

TEAMS: dict[str, TeamPolicy] = {
    "greedy": greedy,
    "aware": aware,
    "probabilistic": probabilistic,
    "greedy_probabilistic": greedy_probabilistic,
}


def mixed(positions: torch.Tensor, size: int, generator: torch.Generator | None = None, *,
          members: Sequence[str]) -> torch.Tensor:
    """Teammate p (predators 1..3) follows the rule of team ``members[p - 1]`` (with its
    default options); predator 0, when a team rule plays it (the all-hand-coded baseline,
    team rollouts), follows the first member's. Each distinct rule is called once."""
    slots = (members[0], *members)  # the rule of predators 0..3
    moves = {name: TEAMS[name](positions, size, generator) for name in dict.fromkeys(slots)}  # [B, 4] each
    return torch.stack([moves[name][:, p] for p, name in enumerate(slots)], dim=-1)


TEAMS["mixed"] = mixed


def noisy(team: TeamPolicy, epsilon: float, positions: torch.Tensor, size: int,
          generator: torch.Generator | None = None) -> torch.Tensor:
    """``team``, but each predator moves uniformly at random with probability ``epsilon``
    (the thesis code's eps-random agent around each teammate)."""
    actions = team(positions, size, generator)  # [B, 4]
    explore = torch.rand(actions.shape, generator=generator, device=actions.device) < epsilon
    random = torch.randint(NUM_MOVES, actions.shape, generator=generator, device=actions.device)
    return torch.where(explore, random, actions)


def make_team(name: str, **options) -> TeamPolicy:
    """The team ``name`` with its options (``options.TEAM_OPTIONS``; ``team.<option>=`` on the
    command line); ``epsilon`` above 0 wraps it in ``noisy``."""
    if name not in TEAMS:
        raise ValueError(f"team {name!r} is unknown: choose one of {', '.join(TEAMS)}")
    team = partial(TEAMS[name], **team_keywords(name, options))
    epsilon = float(options.get("epsilon", 0.0))
    return partial(noisy, team, epsilon) if epsilon > 0 else team
