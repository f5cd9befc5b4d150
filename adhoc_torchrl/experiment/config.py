"""Checks on the command line and the composed config, so that bad input gets one
clear line naming the bad value and what is allowed, before anything is written."""
from __future__ import annotations

import re
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from adhoc_torchrl.learning.learner import LearnerConfig
from adhoc_torchrl.planning.types import SearchConfig
from adhoc_torchrl.envs.teams import make_team
from adhoc_torchrl.envs.rules import MIN_SIZE

GROUPS = ("agent", "team", "world")
CONF_DIR = Path(__file__).resolve().parents[2] / "conf"


class ConfigError(ValueError):
    """A bad setting; its message is one line."""


def compose_config(*overrides: str) -> DictConfig:
    """The training script's config with ``overrides``, composed in-process (tests, benchmarks)."""
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None):
        return compose(config_name="config", overrides=quote_group_values(list(overrides)))


def group_options(conf_dir: Path, group: str) -> list[str]:
    names = [p.stem for p in (conf_dir / group).glob("*.yaml")]
    return sorted(names, key=lambda n: (not n.isdigit(), int(n) if n.isdigit() else 0, n))


def _group_choice(arg: str) -> tuple[str, list[str]] | None:
    """``world=5,10`` -> ("world", ["5", "10"]) (quotes dropped); None for other arguments."""
    match = re.fullmatch(r"(agent|team|world)=(.*)", arg)
    if not match:
        return None
    return match.group(1), [value.strip("'") for value in match.group(2).split(",")]


def check_group_overrides(argv: list[str], conf_dir: Path) -> None:
    """Reject ``agent=``, ``team=`` or ``world=`` values (sweeps included) that name no config."""
    for arg in argv:
        choice = _group_choice(arg)
        if choice is None:
            continue
        group, values = choice
        options = group_options(conf_dir, group)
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


def _check_int(cfg: DictConfig, key: str, minimum: int) -> None:
    value = cfg
    for part in key.split("."):
        value = value[part]
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ConfigError(f"{key}={value!r} is invalid: must be an integer >= {minimum}")


def _check_section(cfg: DictConfig, section: str, build) -> None:
    """Build a section's settings object; its one-line ValueError names the key."""
    try:
        build(cfg[section])
    except (ValueError, TypeError) as error:
        raise ConfigError(f"{section}.{error}") from None


def team_options(cfg: DictConfig) -> dict:
    """The team group's settings other than its name: ``make_team``'s options."""
    return {key: value for key, value in OmegaConf.to_container(cfg.team).items() if key != "name"}


def validate(cfg: DictConfig, known_agents, known_teams) -> None:
    """Check the composed config's values."""
    if cfg.agent.name not in known_agents:
        raise ConfigError(f"agent={cfg.agent.name} is not available: choose one of {', '.join(known_agents)}")
    if cfg.team.name not in known_teams:
        raise ConfigError(f"team={cfg.team.name} is not available: choose one of {', '.join(known_teams)}")
    try:
        make_team(cfg.team.name, **team_options(cfg))
    except ValueError as error:
        raise ConfigError(str(error)) from None
    _check_int(cfg, "world.size", MIN_SIZE)
    _check_int(cfg, "world.max_steps", 1)
    _check_int(cfg, "eval.episodes", 1)
    _check_int(cfg, "eval.seed", 0)
    _check_int(cfg, "seed", 0)
    _check_int(cfg, "threads", 1)
    if not 0 <= float(cfg.train.epsilon) <= 1:
        raise ConfigError(f"train.epsilon={cfg.train.epsilon} is invalid: must lie in [0, 1]")
    after = list(cfg.train.evaluate_after)
    if not after or any(isinstance(c, bool) or not isinstance(c, int) or c < 1 for c in after):
        raise ConfigError(f"train.evaluate_after={after} is invalid: must be a non-empty list of integers >= 1")
    if not 0 < float(cfg.eval.confidence) < 1:
        raise ConfigError(f"eval.confidence={cfg.eval.confidence} is invalid: must lie strictly between 0 and 1")
    _check_section(cfg, "planner", lambda p: SearchConfig(p.playouts, p.depth, p.c, p.width))
    if cfg.planner.rollout not in ("random", "team"):
        raise ConfigError(f"planner.rollout={cfg.planner.rollout} is invalid: choose random or team")
    _check_int(cfg, "planner.parallel_batch", 1)
    _check_int(cfg, "planner.min_tree_playouts", 1)
    _check_section(cfg, "learner", lambda l: LearnerConfig(**l))
    if str(cfg.device) != "cpu" and not str(cfg.device).startswith("cuda"):
        raise ConfigError(f"device={cfg.device} is invalid: choose cpu or cuda[:index]")
    if cfg.agent.name == "dqn":
        check_dqn(cfg.agent)


DQN_LOSSES = ("l2", "l1", "smooth_l1")


def check_dqn(agent: DictConfig) -> None:
    """Check ``agent=dqn``'s hyperparameters (``conf/agent/dqn.yaml``)."""

    def number(key: str, integer: bool = False):
        value = agent[key]
        kinds = (int,) if integer else (int, float)
        if isinstance(value, bool) or not isinstance(value, kinds):
            raise ConfigError(f"agent.{key}={value!r} is invalid: must be {'an integer' if integer else 'a number'}")
        return value

    for key in ("hidden", "layers", "batch_size", "capacity", "eps_steps"):
        if number(key, integer=True) < 1:
            raise ConfigError(f"agent.{key}={agent[key]!r} is invalid: must be an integer >= 1")
    if number("learning_starts", integer=True) < 0:
        raise ConfigError(f"agent.learning_starts={agent.learning_starts!r} is invalid: must be an integer >= 0")
    if not number("lr") > 0:
        raise ConfigError(f"agent.lr={agent.lr!r} is invalid: must be > 0")
    if not 0 <= number("gamma") < 1:
        raise ConfigError(f"agent.gamma={agent.gamma!r} is invalid: must lie in [0, 1)")
    if not number("updates_per_step") > 0:
        raise ConfigError(f"agent.updates_per_step={agent.updates_per_step!r} is invalid: must be > 0")
    target = agent.target_update
    if target != "soft" and (isinstance(target, bool) or not isinstance(target, int) or target < 1):
        raise ConfigError(f"agent.target_update={target!r} is invalid: must be an integer >= 1 (hard update every so many gradient steps) or soft")
    if not 0 < number("tau") <= 1:
        raise ConfigError(f"agent.tau={agent.tau!r} is invalid: must lie in (0, 1]")
    for key in ("eps_init", "eps_end"):
        if not 0 <= number(key) <= 1:
            raise ConfigError(f"agent.{key}={agent[key]!r} is invalid: must lie in [0, 1]")
    if agent.eps_end > agent.eps_init:
        raise ConfigError(f"agent.eps_end={agent.eps_end!r} is invalid: must be <= agent.eps_init={agent.eps_init!r}")
    if agent.loss_function not in DQN_LOSSES:
        raise ConfigError(f"agent.loss_function={agent.loss_function!r} is invalid: choose one of {', '.join(DQN_LOSSES)}")
    if not isinstance(agent.double_dqn, bool):
        raise ConfigError(f"agent.double_dqn={agent.double_dqn!r} is invalid: must be true or false")
