"""The command line: ``adhoc-train`` (``python train.py``) runs an experiment or a sweep,
``adhoc-report`` turns a sweep into the thesis's table.

    adhoc-train agent=mcts team=aware world=20
    adhoc-train -m agent=handcoded,random team=greedy,aware world=5,10,20
    adhoc-report outputs/multirun/<date>/<time>
"""
from __future__ import annotations

import logging
import os
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf

from adhoc_torchrl.envs.options import TEAM_OPTIONS
from adhoc_torchrl.experiment.checkpoint import CHECKPOINT, CheckpointError, run_is_complete
from adhoc_torchrl.experiment.signals import Terminated, hold_interrupt, interrupt_if_pressed, release_interrupt
from adhoc_torchrl.experiment.config import (
    CONFIG_PACKAGE, ConfigError, check_command_line, check_group_overrides, group_options, quote_group_values,
    torch_threads, validate,
)

# Nothing here loads torch: a bad config is refused in about a second; the run's own
# modules are imported once the config has passed.
AGENTS = group_options("agent")  # the registry's names (agents/registry.py; a test holds them equal)
TEAMS = list(TEAM_OPTIONS)

log = logging.getLogger("train")

def run_dir_given(argv: list[str]) -> Path | None:
    """The ``hydra.run.dir=`` of a single run's command line, if any."""
    if any(arg in ("-m", "--multirun") for arg in argv):
        return None
    given = [arg.split("=", 1)[1] for arg in argv if arg.startswith("hydra.run.dir=")]
    return Path(given[-1]) if given else None


def describe(cfg: DictConfig, evaluation: dict, learns: bool) -> str:
    """One evaluation as a line: the score, its interval, the capped count."""
    after = evaluation["after_episodes"]
    when = f"after {after} training episode{'' if after == 1 else 's'}" if learns else "(learns nothing)"
    if evaluation["episodes"] < 2:
        interval = "one episode: no interval"
    else:
        interval = f"{evaluation['confidence']:.0%} CI [{evaluation['low']:.2f}, {evaluation['high']:.2f}]"
    return (f"{cfg.agent.name} with {evaluation.get('team', cfg.team.name)} on {cfg.world.size}x{cfg.world.size} {when}: "
            f"{evaluation['mean']:.2f} steps to capture, {interval}, {evaluation['capped']}/{evaluation['episodes']} capped")


@hydra.main(config_path=CONFIG_PACKAGE, config_name="config", version_base=None)
def main(cfg: DictConfig) -> None:
    os.environ.setdefault("RL_LOGGING_LEVEL", "WARNING")  # TorchRL's INFO lines (read when it loads) would break the bar
    try:
        validate(cfg, AGENTS, TEAMS)
    except ConfigError as error:
        sys.exit(f"error: {error}")
    hydra_cfg = HydraConfig.get()
    run_dir = Path(hydra_cfg.runtime.output_dir)
    quiet = hydra_cfg.mode == RunMode.MULTIRUN or not sys.stderr.isatty()
    try:
        from adhoc_torchrl.experiment.protocol import run

        release_interrupt()  # held (a single run) while Hydra starts and torch loads
        if run_is_complete(cfg, run_dir):
            log.info(f"the run in {run_dir} is complete: nothing to do")
            return
        log.info(f"run directory: {run_dir}; torch threads: {torch_threads(cfg.threads)} (threads={cfg.threads})")
        run(cfg, run_dir, progress=not quiet, announce=lambda evaluation, learns: log.info(describe(cfg, evaluation, learns)))
    except CheckpointError as error:
        sys.exit(f"error: {error}")
    except KeyboardInterrupt as interrupt:
        kept = "the last complete checkpoint is in" if (run_dir / CHECKPOINT).exists() else "no checkpoint yet in"
        print(f"interrupted: {kept} {run_dir}; resume with hydra.run.dir={run_dir}", file=sys.stderr)
        sys.exit(143 if isinstance(interrupt, Terminated) else 130)
    log.info(f"results: {run_dir / 'results.json'}")


def resume_arguments(argv: list[str]) -> list[str]:
    """``resume=<run dir>``: the run's own overrides (from its ``.hydra/overrides.yaml``),
    then the ones given with it, in that directory."""
    given = [arg for arg in argv if arg.startswith("resume=")]
    if not given:
        return argv
    run_dir = Path(given[-1].split("=", 1)[1])
    saved = run_dir / ".hydra" / "overrides.yaml"
    if not saved.is_file():
        raise ConfigError(f"resume={run_dir} is not a run directory: it has no .hydra/overrides.yaml")
    extra = [arg for arg in argv if not arg.startswith("resume=")]
    keys = {arg.split("=", 1)[0].lstrip("+~") for arg in extra}
    kept = [arg for arg in OmegaConf.load(saved) if arg.split("=", 1)[0].lstrip("+~") not in keys | {"hydra.run.dir"}]
    return [*kept, *extra, f"hydra.run.dir={run_dir}"]


def make_output_dirs(argv: list[str]) -> None:
    """Create a given ``hydra.run.dir`` or ``hydra.sweep.dir`` (the config has passed), so
    that one that cannot be written is refused in one line rather than in Hydra's traceback."""
    for arg in argv:
        key, _, value = arg.partition("=")
        if key not in ("hydra.run.dir", "hydra.sweep.dir") or "${" in value:
            continue
        try:
            Path(value).mkdir(parents=True, exist_ok=True)
            probe = Path(value) / ".write-test"
            probe.touch()
            probe.unlink()
        except OSError as error:
            raise ConfigError(f"{key}={value} cannot be written: {error.strerror or error}") from None


def preflight(argv: list[str]) -> str | None:
    """Everything refused before Hydra writes a run directory: bad groups and values
    (each job of a sweep), a directory that cannot be written, and a run directory
    holding another config's checkpoint. Returns the line to print and stop with, if any."""
    check_group_overrides(argv)
    jobs = check_command_line(argv, AGENTS, TEAMS)
    run_dir = run_dir_given(argv)
    if run_dir is not None and len(jobs) == 1 and run_is_complete(jobs[0], run_dir):
        return f"the run in {run_dir} is complete: nothing to do"
    if jobs:
        make_output_dirs(argv)
    return None


def train() -> None:
    """The ``adhoc-train`` command (and ``python train.py``): one run, or a sweep with -m."""
    hold_interrupt()
    sweep = any(arg in ("-m", "--multirun") for arg in sys.argv[1:])
    try:
        sys.argv[1:] = resume_arguments(sys.argv[1:])
        done = preflight(sys.argv[1:])
        if sweep:  # the launcher takes Ctrl-C from here on: each job keeps its checkpoint
            release_interrupt()
        else:
            interrupt_if_pressed()
    except (ConfigError, CheckpointError) as error:
        sys.exit(f"error: {error}")
    except KeyboardInterrupt:
        print("interrupted before the run started: nothing was written", file=sys.stderr)
        sys.exit(130)
    if done:
        print(done)
        sys.exit(0)
    if sweep:  # an interrupted parallel sweep's worker semaphores are cleaned up, not worth a warning
        os.environ.setdefault("PYTHONWARNINGS", "ignore:resource_tracker:UserWarning")
    sys.argv[1:] = quote_group_values(sys.argv[1:])
    try:
        main()
    except KeyboardInterrupt:  # inside Hydra: before a run began, or a sweep's launcher while its jobs ran
        if sweep:
            print("interrupted: each job keeps its last checkpoint; resume the sweep with the same command "
                  "and the same hydra.sweep.dir", file=sys.stderr)
        else:
            print("interrupted before the run started", file=sys.stderr)
        sys.exit(130)


if __name__ == "__main__":
    train()
