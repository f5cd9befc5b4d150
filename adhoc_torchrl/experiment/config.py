"""The run's config: ``RunConfig`` and the agents' and teams' settings as typed nodes in Hydra's
ConfigStore; ``compose_config`` and ``validate``, the one check of a composed config, each refusal
one line. Each section lives beside the code it configures (``world`` in ``envs/options.py``,
``train`` in ``experiment/schedule.py``, ``planner`` in ``planning/types.py``, ``learner`` in
``learning/config.py``); ``eval`` and ``logger`` are here, as their code loads torch. Torch-free:
a command line is checked before torch loads. Hydra refuses a value of the wrong type as it
composes; each class checks its ranges.
"""
from __future__ import annotations

from dataclasses import Field, dataclass, field, fields, make_dataclass
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, OmegaConf

from adhoc_torchrl.agents.config import DQNConfig
from adhoc_torchrl.envs.options import MAX_SIZE, MIN_SIZE, TEAM_OPTIONS, WorldConfig
from adhoc_torchrl.experiment.schedule import TrainConfig
from adhoc_torchrl.learning.config import LearnerConfig, LibraryConfig
from adhoc_torchrl.machine import check_device
from adhoc_torchrl.planning.types import PlannerConfig
from adhoc_torchrl.seeding import MAX_SEED
from adhoc_torchrl.settings import Settings, declared, flag, integer, integer_or, number, requirement, text

GROUPS = ("agent", "team", "world", "planner")
AGENT_SETTINGS: dict[str, type[Settings]] = {"dqn": DQNConfig, "mcts_library": LibraryConfig}  # under agent.*


class ConfigError(ValueError):
    """A bad setting; its message is one line."""


@dataclass(frozen=True)
class EvalConfig(Settings):
    episodes: int = integer(100, minimum=1, doc="evaluation episodes, all played as one batch")
    seed: int = integer(20240501, minimum=0, maximum=2**63 - 1, doc="fixes the evaluation start states for every agent, team and seed")
    confidence: float = number(0.9, 0, 1, low_open=True, high_open=True, doc="level of the t-interval")
    truth_states: int = integer(1000, minimum=0, doc="the most states of an evaluation's play on which the learned models "
                                "are measured against the true ones (docs/learning.md, Models against the truth); 0: off")
    truth_team_draws: int = integer(512, minimum=1, doc="draws of the true team per measured state, whose shares are its action distribution")
    truth_world_samples: int = integer(256, minimum=1, doc="world-model samples per measured state, whose shares are its next-state distribution")


@dataclass(frozen=True)
class LoggerConfig(Settings):
    tensorboard: bool = flag(True, doc="write TensorBoard events under the run directory's tensorboard/")


@dataclass(frozen=True)
class RunConfig(Settings):
    seed: int = integer(0, minimum=0, maximum=MAX_SEED, doc="training streams (env, agent, models); evaluation starts do not depend on it")
    device: str = text("cpu", doc="cpu or cuda[:index]")
    threads: int | str = integer_or("auto", ["auto"], minimum=1,
                                    doc="torch CPU threads; auto: this process's cores, shared by the jobs a launcher runs side by side")
    world: WorldConfig = field(default_factory=WorldConfig)
    train: TrainConfig = field(default_factory=TrainConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    learner: LearnerConfig = field(default_factory=LearnerConfig)
    logger: LoggerConfig = field(default_factory=LoggerConfig)
    agent: Any = MISSING  # the agent group's node
    team: Any = MISSING  # the team group's node

    def __post_init__(self) -> None:
        super().__post_init__()
        check_device(self.device)


SECTIONS: dict[str, type[Settings]] = {f.name: f.default_factory for f in fields(RunConfig) if callable(f.default_factory)}


def schema() -> list[tuple[str, str, type[Settings]]]:
    """(section, key prefix, settings class) of every part a config may hold, in the docs' order."""
    return [*((s, f"{s}.", cls) for s, cls in SECTIONS.items() if s != "logger"),
            *((f"agent={a}", "agent.", cls) for a, cls in AGENT_SETTINGS.items()),
            *((f"team={t}", "team.", cls) for t, cls in TEAM_OPTIONS.items()), ("logger", "logger.", LoggerConfig), ("run", "", RunConfig)]


def setting_fields() -> dict[str, Field]:
    """Every setting by its key (``planner.c``), every agent's and team's included."""
    return {prefix + f.name: f for _, prefix, cls in schema() for f in declared(cls)}


def group_options(group: str) -> list[str]:
    """The config files of ``group`` (``agent``, ``team``, ``world``), sizes in numeric order."""
    from importlib.resources import files

    names = [p.name[: -len(".yaml")] for p in files("adhoc_torchrl.conf").joinpath(group).iterdir() if p.name.endswith(".yaml")]
    return sorted(names, key=lambda n: (not n.isdigit(), int(n) if n.isdigit() else 0, n))


def node(settings: type, group: str = "", name: str = "") -> DictConfig:
    """The typed node of ``settings`` (with the group option's ``name`` beside its fields, for an
    agent or a team), open to overrides: OmegaConf makes a frozen dataclass's node read-only."""
    if name:  # a class of this module, so that a launcher can pickle the configs of it
        frozen = not hasattr(settings, "__dataclass_params__") or settings.__dataclass_params__.frozen
        settings = make_dataclass(group.title() + name.title().replace("_", ""), [("name", str, field(default=name))],
                                  bases=(settings,), frozen=frozen)
        settings.__module__, globals()[settings.__name__] = __name__, settings
    cfg = OmegaConf.structured(settings)
    for part in [cfg, *(cfg[key] for key in cfg if not OmegaConf.is_missing(cfg, key) and isinstance(cfg[key], DictConfig))]:
        OmegaConf.set_readonly(part, False)
    return cfg


def register() -> None:
    """Store the typed nodes in Hydra's ConfigStore: ``run_settings`` (config.yaml's base),
    ``agent/<name>_settings`` and ``team/<name>_settings`` (each group file's base); and
    ``${allowed:<key>}``, a setting's allowed values in words (for the help text)."""
    OmegaConf.register_new_resolver("allowed", lambda key: setting_fields()[key].metadata["allowed"], replace=True)
    store = ConfigStore.instance()
    store.store(name="run_settings", node=node(RunConfig))
    for agent in group_options("agent"):
        store.store(group="agent", name=f"{agent}_settings", node=node(AGENT_SETTINGS.get(agent, Settings), "agent", agent))
    for team, options in TEAM_OPTIONS.items():
        store.store(group="team", name=f"{team}_settings", node=node(options, "team", team))


def override_key(override: str) -> str:
    """The key an override sets, adds (``+``) or removes (``~``)."""
    return override.split("=", 1)[0].lstrip("+~")


def quote_group_values(overrides: list[str]) -> list[str]:
    """Quote group choices: Hydra reads ``world=20`` as the integer 20, which it refuses
    as a config name, while ``world='20'`` selects ``conf/world/20.yaml``."""
    quoted = []
    for override in overrides:
        group, _, values = override.partition("=")
        quoted.append(f"{group}=" + ",".join(f"'{v.strip(chr(39))}'" for v in values.split(",")) if group in GROUPS and values else override)
    return quoted


def compose_config(*overrides: str, hydra: bool = False) -> DictConfig:
    """The training script's config with ``overrides``, composed in-process (the command line's
    check, tests, benchmarks); ``hydra`` keeps Hydra's own node. Hydra's refusal of an override
    (a value of the wrong type, an unknown key or group option) is a one-line ``ConfigError``."""
    from hydra import compose, initialize_config_module
    from hydra.errors import HydraException

    group = next((override_key(o) for o in overrides if o.startswith("~") and override_key(o) in GROUPS), None)
    if group:  # Hydra would drop the group's choice and leave its settings at their defaults
        raise ConfigError(f"{group} cannot be removed: choose one of {', '.join(group_options(group))}")
    try:
        with initialize_config_module(config_module="adhoc_torchrl.conf", version_base=None):
            return compose(config_name="config", overrides=quote_group_values(list(overrides)), return_hydra_config=hydra)
    except HydraException as error:
        raise ConfigError(refusal(error, overrides)) from None


def not_a_setting(key: str) -> ConfigError:
    """The refusal of an unknown key, naming the closest valid one."""
    import difflib

    close = difflib.get_close_matches(key, list(setting_fields()), n=1, cutoff=0.5)
    return ConfigError(f"{key} is not a setting{f': did you mean {close[0]}?' if close else ''} (docs/configuration.md lists them)")


def refusal(error: Exception, overrides: tuple[str, ...] = ()) -> str:
    """Hydra's refusal of ``overrides`` as one line naming the bad value or key and what is allowed."""
    from hydra.errors import MissingConfigException, OverrideParseException
    from omegaconf.errors import ConfigAttributeError, ConfigKeyError, ValidationError

    cause = error.__cause__
    key = (getattr(cause, "full_key", None) or "").split("[")[0]  # a list's item: the list
    if isinstance(error, OverrideParseException):
        return f"{error.override} cannot be read: {error.message.splitlines()[0]} (Hydra's override grammar)"
    if isinstance(error, MissingConfigException) and error.options is not None:
        group, _, name = str(error.missing_cfg_file).rpartition("/")
        options = group_options(group) if group in GROUPS else sorted(error.options)
        hint = f" (or world.size=N for any N in [{MIN_SIZE}, {MAX_SIZE}])" if group == "world" else ""
        return f"{group}={name} is not available: choose one of {', '.join(options)}{hint}"
    if isinstance(cause, (ConfigAttributeError, ConfigKeyError)) and key:  # the override names the key, Hydra its first unknown part
        given = (override_key(override) for override in overrides)
        return str(not_a_setting(next((k for k in given if f"{k}.".startswith(f"{key}.")), key)))
    if isinstance(cause, ValidationError) and key in setting_fields():
        return f"{key}={cause.value!r} is invalid: {requirement(setting_fields()[key])}"
    return str(error).strip().splitlines()[0]


def validate(cfg: DictConfig) -> None:
    """Check a composed config: each key declared and present, each section built into its
    settings class (which checks its values), the top-level settings too."""
    sections = {key: part for key, part in cfg.items() if isinstance(part, DictConfig)}
    for prefix, part in [("", cfg), *((f"{key}.", part) for key, part in sections.items())]:
        keys = [f.name for f in fields(OmegaConf.get_type(part))]
        if unknown := [key for key in part if key not in keys]:
            raise not_a_setting(prefix + unknown[0])
        if removed := [key for key in keys if key not in part]:
            raise ConfigError(f"{prefix}{removed[0]} cannot be removed: every setting has a value")
    try:
        RunConfig(**{f.name: cfg[f.name] for f in declared(RunConfig)})
        for key, part in sections.items():
            try:
                OmegaConf.to_object(part)
            except ValueError as error:
                raise ValueError(f"{key}.{error}") from None
    except ValueError as error:
        raise ConfigError(str(error)) from None


register()
