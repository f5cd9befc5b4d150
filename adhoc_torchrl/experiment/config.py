"""The run's config: its sections as settings dataclasses registered with Hydra, and the
checks Hydra cannot make, so that bad input gets one clear line naming the bad value
and what is allowed, before anything is written.

Every setting's default and check lives in its dataclass (``settings.Settings``):
``WorldConfig``, ``TrainConfig``, ``EvalConfig``, ``LoggerConfig`` and ``RunConfig``
here, ``PlannerConfig`` in ``planning/types.py``, ``LearnerConfig`` in
``learning/config.py`` (and ``LibraryConfig``), ``DQNConfig`` in ``agents/config.py`` and the team options in
``envs/options.py``: all torch-free, so a command line is checked before torch loads. ``register``
stores their defaults in Hydra's ConfigStore, where ``conf/`` picks them up;
``python train.py --cfg job`` prints the whole composed config.
"""
from __future__ import annotations

import os
import re
from dataclasses import MISSING, dataclass, field, fields

from hydra.core.config_store import ConfigStore
from omegaconf import DictConfig, OmegaConf

from adhoc_torchrl.agents.config import DQNConfig
from adhoc_torchrl.envs.options import MIN_SIZE, TEAM_OPTIONS, team_keywords
from adhoc_torchrl.experiment.checkpoint import flat_config
from adhoc_torchrl.experiment.signals import reraise_interrupt
from adhoc_torchrl.learning.config import LearnerConfig, LibraryConfig
from adhoc_torchrl.planning.types import PlannerConfig
from adhoc_torchrl.seeding import MAX_SEED
from adhoc_torchrl.settings import Settings, flag, integer, integer_or, integers, number, text

CONFIG_PACKAGE = "pkg://adhoc_torchrl.conf"  # conf/ at the repository's top, packaged as adhoc_torchrl.conf


class ConfigError(ValueError):
    """A bad setting; its message is one line."""


def compose_config(*overrides: str) -> DictConfig:
    """The training script's config with ``overrides``, composed in-process (tests, benchmarks)."""
    from hydra import compose, initialize_config_module

    with initialize_config_module(config_module="adhoc_torchrl.conf", version_base=None):
        return compose(config_name="config", overrides=quote_group_values(list(overrides)))


def group_options(group: str) -> list[str]:
    """The config files of ``group`` (``agent``, ``team``, ``world``), sizes in numeric order."""
    from importlib.resources import files

    names = [p.name[: -len(".yaml")] for p in files("adhoc_torchrl.conf").joinpath(group).iterdir() if p.name.endswith(".yaml")]
    return sorted(names, key=lambda n: (not n.isdigit(), int(n) if n.isdigit() else 0, n))


def _group_choice(arg: str) -> tuple[str, list[str]] | None:
    """``world=5,10`` -> ("world", ["5", "10"]) (quotes dropped); None for other arguments."""
    match = re.fullmatch(r"(agent|team|world)=(.*)", arg)
    if not match:
        return None
    return match.group(1), [value.strip("'") for value in match.group(2).split(",")]


def check_group_overrides(argv: list[str]) -> None:
    """Reject ``agent=``, ``team=`` or ``world=`` values (sweeps included) that name no config."""
    for arg in argv:
        choice = _group_choice(arg)
        if choice is None:
            continue
        group, values = choice
        options = group_options(group)
        for value in values:
            if value not in options:
                hint = f" (or world.size=N for any N >= {MIN_SIZE})" if group == "world" else ""
                raise ConfigError(f"{group}={value} is not available: choose one of {', '.join(options)}{hint}")


def quote_group_values(argv: list[str]) -> list[str]:
    """Quote group choices: Hydra reads ``world=20`` as the integer 20, which it
    refuses as a config name, while ``world='20'`` selects ``conf/world/20.yaml``."""
    quoted = []
    for arg in argv:
        choice = _group_choice(arg)
        if choice is not None and choice[1] != [""]:
            group, values = choice
            arg = f"{group}=" + ",".join(f"'{value}'" for value in values)
        quoted.append(arg)
    return quoted


@dataclass(frozen=True)
class WorldConfig(Settings):
    """The ``world`` section; ``size`` comes from the world group (``world=5|10|20``)."""

    size: int = integer(5, minimum=MIN_SIZE)  # any size >= 3 via world.size=N
    max_steps: int = integer(500, minimum=1)  # step cap: a capped episode scores the cap and is counted
    prey_can_stay: bool = flag(True)  # the prey's 5 moves, stay included (the thesis code); false: the thesis text's 4


@dataclass(frozen=True)
class TrainConfig(Settings):
    epsilon: float = number(0.9, 0, 1)  # exploration of the ad hoc agent in training episodes
    evaluate_after: list = integers([1, 50, 200], minimum=1)  # training episodes after which it is evaluated; training stops at the last
    team_schedule: list = field(default_factory=list)  # [[team, episodes], ...]: the team changes without notice (replaces team=); [] keeps team=

    def __post_init__(self) -> None:
        super().__post_init__()
        kinds = list(TEAM_OPTIONS)
        for entry in self.team_schedule:
            if (isinstance(entry, str) or len(entry) != 2 or str(entry[0]) not in kinds
                    or isinstance(entry[1], bool) or not isinstance(entry[1], int) or entry[1] < 1):
                raise ValueError(f"team_schedule={list(map(list, self.team_schedule))} is invalid: must list "
                                 f"[team, episodes] pairs, each team one of {', '.join(kinds)} and episodes >= 1")
        covered = sum(int(episodes) for _, episodes in self.team_schedule)
        if self.team_schedule and covered < max(self.evaluate_after):
            raise ValueError(f"team_schedule={list(map(list, self.team_schedule))} is invalid: it covers {covered} "
                             f"episodes, train.evaluate_after reaches {max(self.evaluate_after)}")


@dataclass(frozen=True)
class EvalConfig(Settings):
    episodes: int = integer(100, minimum=1)  # evaluation episodes, all played as one batch
    seed: int = integer(20240501, minimum=0, maximum=2**63 - 1)  # fixes the evaluation start states for every agent, team and seed
    confidence: float = number(0.9, 0, 1, low_open=True, high_open=True)  # t-interval level


@dataclass(frozen=True)
class LoggerConfig(Settings):
    tensorboard: bool = flag(True)


@dataclass(frozen=True)
class RunConfig(Settings):
    """The top-level settings; the sections are ``SECTIONS``."""

    seed: int = integer(0, minimum=0, maximum=MAX_SEED)  # training streams (env, agent, models); evaluation starts do not depend on it
    device: str = text("cpu")  # cpu or cuda[:index]
    threads: int | str = integer_or("auto", ["auto"], minimum=1)  # torch CPU threads; auto: this process's cores, shared by the jobs a launcher runs side by side

    def __post_init__(self) -> None:
        super().__post_init__()
        if not re.fullmatch(r"cpu|cuda(:\d+)?", self.device):
            raise ValueError(f"device={self.device} is invalid: choose cpu or cuda[:index]")
        if self.device.startswith("cuda"):
            import torch

            index = int(self.device.partition(":")[2] or 0)
            if index >= torch.cuda.device_count():
                visible = torch.cuda.device_count()
                raise ValueError(f"device={self.device} is not available: this torch {torch.__version__} sees {visible} CUDA "
                                 f"device{'s' if visible != 1 else ''}; use device=cpu, or see the README's GPU set-up")


def available_cores() -> int:
    """The cores this process may run on (its affinity where the OS says)."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def jobs_side_by_side() -> int:
    """How many jobs of this sweep run at once on this machine's cores: the joblib
    launcher's ``n_jobs`` (-1: one per core), else 1 (a single run, Hydra's
    sequential sweep, or a Slurm job, whose allocation is the process's cores)."""
    from hydra.core.hydra_config import HydraConfig

    if not HydraConfig.initialized():
        return 1
    n_jobs = HydraConfig.get().launcher.get("n_jobs")
    if n_jobs is None:
        return 1
    return available_cores() if int(n_jobs) < 1 else int(n_jobs)


def torch_threads(threads: int | str) -> int:
    """The ``threads`` setting as a count: ``auto`` is the cores this process may use
    divided among the jobs running side by side (at least 1)."""
    if threads != "auto":
        return int(threads)
    return max(1, available_cores() // jobs_side_by_side())


SECTIONS: dict[str, type[Settings]] = {
    "world": WorldConfig,
    "train": TrainConfig,
    "planner": PlannerConfig,
    "learner": LearnerConfig,
    "eval": EvalConfig,
    "logger": LoggerConfig,
}


def defaults(cls: type[Settings]) -> dict:
    """A settings class's defaults as a plain dict (the node Hydra composes)."""
    values = {}
    for f in fields(cls):
        values[f.name] = f.default if f.default is not MISSING else f.default_factory()
    return values


AGENT_SETTINGS = {"dqn": DQNConfig, "mcts_library": LibraryConfig}  # the agents with settings of their own, under agent.*


def register() -> None:
    """Store every default in Hydra's ConfigStore: ``run_settings`` (config.yaml's base),
    ``agent/<name>_settings`` and ``team/<name>_settings`` (the group files' bases).

    The nodes are plain (untyped) so that a bad value reaches ``validate`` and its
    one-line message rather than a typed merge error."""
    store = ConfigStore.instance()
    run = defaults(RunConfig) | {section: defaults(cls) for section, cls in SECTIONS.items()}
    run["world"]["size"] = "???"  # the world group sets it
    store.store(name="run_settings", node=run)
    for agent, settings in AGENT_SETTINGS.items():
        store.store(group="agent", name=f"{agent}_settings", node=defaults(settings))
    for team, options in TEAM_OPTIONS.items():
        store.store(group="team", name=f"{team}_settings", node=defaults(options))


def team_options(cfg: DictConfig) -> dict:
    """The team group's settings other than its name: ``make_team``'s options."""
    return {key: value for key, value in OmegaConf.to_container(cfg.team, resolve=True).items() if key != "name"}


def team_at(cfg: DictConfig, episode: int) -> tuple[str, dict]:
    """The team (name, options) that plays training episode ``episode`` (1-based; an
    evaluation after episode k plays with episode k's team): ``team=`` with its options,
    or under ``train.team_schedule`` the scheduled team with its default options."""
    if not cfg.train.team_schedule:
        return cfg.team.name, team_options(cfg)
    last = 0
    for name, episodes in cfg.train.team_schedule:
        last += int(episodes)
        if episode <= last:
            return str(name), {}
    return str(cfg.train.team_schedule[-1][0]), {}


def validate(cfg: DictConfig, known_agents, known_teams) -> None:
    """Check the composed config: every section built into its settings class."""
    if cfg.agent.name not in known_agents:
        raise ConfigError(f"agent={cfg.agent.name} is not available: choose one of {', '.join(known_agents)}")
    if cfg.team.name not in known_teams:
        raise ConfigError(f"team={cfg.team.name} is not available: choose one of {', '.join(known_teams)}")
    try:
        team_keywords(cfg.team.name, team_options(cfg))
        RunConfig(**{f.name: cfg[f.name] for f in fields(RunConfig)})
        for section, settings in SECTIONS.items():
            settings.from_section(OmegaConf.to_container(cfg[section], resolve=True), section)
        if cfg.agent.name in AGENT_SETTINGS:
            AGENT_SETTINGS[cfg.agent.name].from_section(OmegaConf.to_container(cfg.agent, resolve=True), "agent")
    except ValueError as error:
        raise ConfigError(str(error)) from None


MULTIRUN_FLAGS = ("-m", "--multirun")


def _job_overrides(argv: list[str]) -> list[list[str]] | None:
    """Each override of the command line as the list of its values (one unless it
    sweeps), hydra's own left out; None where a flag other than -m asks Hydra for
    something else (``--cfg``, ``--help``, ...)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    if any(arg.startswith("-") and arg not in MULTIRUN_FLAGS for arg in argv):
        return None
    choices = []
    for override in OverridesParser.create().parse_overrides(quote_group_values([a for a in argv if a not in MULTIRUN_FLAGS])):
        if override.key_or_group.startswith("hydra"):
            continue
        key = override.get_key_element()
        values = list(override.sweep_string_iterator()) if override.is_sweep_override() else None
        choices.append([f"{key}={value}" for value in values] if values else [override.input_line])
    return choices


def _unknown_key(error: Exception, job: tuple[str, ...]) -> str:
    """Hydra's multi-line refusal of a key as one line naming the closest valid key."""
    import difflib

    found = re.search(r"Could not override '([^']+)'", str(error))
    if found is None:
        return str(error).strip().splitlines()[0]
    key = found.group(1)
    rest = [arg for arg in job if arg.lstrip("+~").split("=")[0] != key]
    known = list(flat_config(OmegaConf.to_container(compose_config(*rest))))
    close = difflib.get_close_matches(key, known, n=1, cutoff=0.5)
    hint = f": did you mean {close[0]}?" if close else ""
    return f"{key} is not a setting{hint} (python train.py --cfg job lists them)"


def check_command_line(argv: list[str], known_agents, known_teams) -> list[DictConfig]:
    """Compose and ``validate`` every config the command line asks for (each job of a
    sweep) before Hydra writes anything; returns them (empty where Hydra is asked for
    something other than runs)."""
    from itertools import product

    choices = _job_overrides(argv)
    if choices is None:
        return []
    configs = []
    for job in product(*choices):
        try:
            cfg = compose_config(*job)
        except Exception as error:  # Hydra and OmegaConf raise several types for a bad override
            reraise_interrupt(error)
            raise ConfigError(_unknown_key(error, job)) from None
        validate(cfg, known_agents, known_teams)
        configs.append(cfg)
    return configs


register()
