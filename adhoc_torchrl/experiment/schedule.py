"""The training schedule (``train.*``): the episodes after which a run is evaluated, and the
team that plays each episode. Torch-free: the command line checks it before torch loads."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterable

from omegaconf import DictConfig, OmegaConf

from adhoc_torchrl.envs.options import TEAM_OPTIONS
from adhoc_torchrl.settings import Settings, integers, listed, number


@dataclass(frozen=True)
class TrainConfig(Settings):
    epsilon: float = number(0.9, 0, 1, doc="exploration of the ad hoc agent in training episodes")
    evaluate_after: list[int] = integers([1, 50, 200], minimum=1, doc="training episodes after which it is evaluated; training stops at the last")
    team_schedule: list[Any] = listed([], "[[team, episodes], ...] covering train.evaluate_after",
                                      doc="the team changes without notice (replaces team=); [] keeps team=")

    def __post_init__(self) -> None:
        super().__post_init__()
        shown, kinds = [list(e) if isinstance(e, (list, tuple)) else e for e in self.team_schedule], list(TEAM_OPTIONS)
        if not all(isinstance(e, list) and len(e) == 2 and str(e[0]) in kinds and type(e[1]) is int and e[1] >= 1 for e in shown):
            raise ValueError(f"team_schedule={shown} is invalid: must list [team, episodes] pairs, each team one of "
                             f"{', '.join(kinds)} and episodes >= 1")
        covered = sum(episodes for _, episodes in shown)
        if shown and covered < max(self.evaluate_after):
            raise ValueError(f"team_schedule={shown} is invalid: it covers {covered} episodes, "
                             f"train.evaluate_after reaches {max(self.evaluate_after)}")


def schedule(evaluate_after: Iterable[int]) -> list[int]:
    """The training episodes after which a run is evaluated, in order, from its
    ``train.evaluate_after``."""
    return sorted(set(int(c) for c in evaluate_after))


def team_options(cfg: DictConfig) -> dict:
    """The team group's settings other than its name: ``make_team``'s options."""
    return {key: value for key, value in OmegaConf.to_container(cfg.team, resolve=True).items() if key != "name"}


def team_at(cfg: DictConfig, episode: int) -> tuple[str, dict]:
    """The team (name, options) that plays training episode ``episode`` (1-based; an
    evaluation after episode k plays with episode k's team): ``team=`` with its options,
    or under ``train.team_schedule`` the scheduled team with its default options."""
    last = 0
    for name, episodes in cfg.train.team_schedule:
        last += int(episodes)
        if episode <= last:
            return str(name), {}
    return (str(cfg.train.team_schedule[-1][0]), {}) if cfg.train.team_schedule else (cfg.team.name, team_options(cfg))
