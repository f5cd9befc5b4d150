"""The world's and the teams' settings (``world.*``, ``team.*``), as settings that check themselves.

Torch-free, so the command line can check a config before loading torch.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, fields

from adhoc_torchrl.settings import Settings, choice, flag, integer, listed, number

MIN_SIZE = 3  # the smallest torus on which the four cells around the prey are distinct
MAX_SIZE = 50  # the largest world a run accepts
MOVE_NAMES = ("up", "down", "left", "right")  # a predator's actions 0..3 (envs/torus.py)
CELL_ORDER = ("right", "left", "up", "down")  # the thesis code's scan of the prey's neighbour cells
HELD_DESTINATION = ("approach", "random")  # the first of each is the default (the thesis code's)
PATHS = ("thesis", "shortest")
RULES = ("greedy", "aware", "probabilistic", "greedy_probabilistic")  # the teams a mixed team's members follow


@dataclass(frozen=True)
class WorldConfig(Settings):
    """``world.*``: the torus and its episodes."""

    size: int = integer(5, minimum=MIN_SIZE, maximum=MAX_SIZE, doc="side of the square torus: world=5|10|20, or world.size=N")
    max_steps: int = integer(500, minimum=1, doc="step cap: a capped episode scores the cap and is counted")
    prey_can_stay: bool = flag(True, doc="the prey's 5 moves, stay included (the thesis code); false: the thesis text's 4")


@dataclass(frozen=True)
class TeamOptions(Settings):
    """What every team takes (the probabilistic teams take nothing else); its subclasses
    add the options of one rule."""

    epsilon: float = number(0.0, 0, 1, doc="each predator's chance of a uniformly random move instead (the thesis code's eps-random agent)")

    def keywords(self) -> dict:
        """The team function's keyword arguments (``epsilon`` wraps the function instead)."""
        return {key: value for key, value in asdict(self).items() if key != "epsilon"}


@dataclass(frozen=True)
class GreedyOptions(TeamOptions):
    """``team=greedy``'s options (``greedy``'s keywords, by name)."""

    cell_order: list[str] = listed(list(CELL_ORDER), f"{', '.join(MOVE_NAMES)}, each once",
                                   doc="the prey's neighbour cells in scan order: ties go to the first")

    def __post_init__(self) -> None:
        super().__post_init__()
        names = MOVE_NAMES
        value = self.cell_order
        if isinstance(value, str) or sorted(map(str, value)) != sorted(names):
            shown = value if isinstance(value, str) else list(value)
            raise ValueError(f"cell_order={shown!r} is invalid: must list {', '.join(names)} once each")

    def keywords(self) -> dict:
        """The team function's keyword arguments."""
        return {**super().keywords(), "cell_order": tuple(MOVE_NAMES.index(str(name)) for name in self.cell_order)}


@dataclass(frozen=True)
class AwareOptions(GreedyOptions):
    """``team=aware``'s options (``aware``'s keywords)."""

    held_destination: str = choice(HELD_DESTINATION[0], HELD_DESTINATION, doc="approach (head there, enter once vacated) or random")
    path: str = choice(PATHS[0], PATHS, doc="thesis: the thesis code's A* first step; shortest: a shortest path, ties in action order")


@dataclass(frozen=True)
class MixedOptions(TeamOptions):
    """``team=mixed``'s options: the rule of each teammate (predators 1, 2, 3), each with
    its default options."""

    members: list[str] = listed(["greedy", "aware", "probabilistic"], f"3 of {', '.join(RULES)}", doc="the rule of predators 1, 2 and 3")

    def __post_init__(self) -> None:
        super().__post_init__()
        kinds = RULES
        value = self.members
        if isinstance(value, str) or len(value) != 3 or any(str(m) not in kinds for m in value):
            shown = value if isinstance(value, str) else list(value)
            raise ValueError(f"members={shown!r} is invalid: must list 3 teams, one per teammate, from {', '.join(kinds)}")

    def keywords(self) -> dict:
        return {**super().keywords(), "members": tuple(map(str, self.members))}


TEAM_OPTIONS: dict[str, type[TeamOptions]] = {
    "greedy": GreedyOptions,
    "aware": AwareOptions,
    "probabilistic": TeamOptions,
    "greedy_probabilistic": TeamOptions,
    "mixed": MixedOptions,
}


def team_keywords(name: str, options: dict) -> dict:
    """The keyword arguments of team ``name``'s function for ``options`` (names as on the
    command line); ``ValueError`` names a bad option or value as ``team.<option>``."""
    if name not in TEAM_OPTIONS:
        raise ValueError(f"team {name!r} is unknown: choose one of {', '.join(TEAM_OPTIONS)}")
    allowed = [f.name for f in fields(TEAM_OPTIONS[name])]
    for key in options:
        if key not in allowed:
            raise ValueError(f"team.{key} is not an option of team {name}: choose from {', '.join(allowed)}")
    try:
        return TEAM_OPTIONS[name](**options).keywords()
    except ValueError as error:
        raise ValueError(f"team.{error}") from None
