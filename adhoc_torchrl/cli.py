"""The command line: ``adhoc-train`` (``python train.py``) runs an experiment or a sweep.

    adhoc-train agent=mcts team=aware world=20
    adhoc-train -m agent=handcoded,random team=greedy,aware world=5,10,20

Every job it asks for (each point of a sweep) is composed and validated, and a given run
directory checked for another config's checkpoint, before Hydra writes anything and before
torch loads; ``train`` turns each known error or interrupt into one line and an exit status.
"""
from __future__ import annotations

import itertools
import logging
import os
import signal
import sys
from contextlib import suppress
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import HydraException
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf, open_dict

from adhoc_torchrl.experiment.checkpoint import (
    CHECKPOINT, CheckpointError, Terminated, interrupt_behind, mark_failed, run_is_complete,
)
from adhoc_torchrl.experiment.config import ConfigError, compose_config, override_key, quote_group_values, refusal, validate
from adhoc_torchrl.machine import machine_line, torch_threads

SWEEP = ("-m", "--multirun")
log = logging.getLogger("train")


def hold_interrupt() -> None:
    """Hold Ctrl-C (block SIGINT) while libraries load: interrupted mid-import, one can be left
    half-loaded and fail later with an error of its own (numpy: an endless recursion), and Hydra's
    config reader with a traceback. Threads started meanwhile inherit the hold; so would a process.
    POSIX only: elsewhere (Windows) Ctrl-C is not held."""
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})


def release_interrupt() -> None:
    """Give Ctrl-C back; one pressed while held raises ``KeyboardInterrupt`` here."""
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


@hydra.main(config_path="pkg://adhoc_torchrl.conf", config_name="config", version_base=None)
def run_job(cfg: DictConfig) -> None:
    """Hydra's task: one run in the directory Hydra made for it (a sweep calls it per job)."""
    os.environ.setdefault("RL_LOGGING_LEVEL", "WARNING")  # TorchRL's INFO lines (read when it loads) would break the bar
    hydra_cfg = HydraConfig.get()
    run_dir = Path(hydra_cfg.runtime.output_dir)
    try:
        from adhoc_torchrl.experiment.protocol import run

        release_interrupt()  # held (a single run) while Hydra starts and torch loads
        if run_is_complete(cfg, run_dir):
            log.info(f"the run in {run_dir} is complete: nothing to do")
            return
        # every start names its machine: a run resumed elsewhere says where each part ran
        log.info(f"run directory: {run_dir}; torch threads: {torch_threads(cfg.threads)} (threads={cfg.threads}); "
                 f"{machine_line(cfg.device)}")
        run(cfg, run_dir, progress=hydra_cfg.mode == RunMode.RUN and sys.stderr.isatty(), announce=log.info)
    except KeyboardInterrupt as interrupt:
        interrupt.run_dir = run_dir  # where ``train`` says to resume
        raise
    except Exception as error:
        if hydra_cfg.mode == RunMode.MULTIRUN:  # Hydra raises it only once every other job has run
            known = isinstance(error, (ConfigError, CheckpointError))
            line = str(error) if known else f"{type(error).__name__}: {error}"
            mark_failed(run_dir, line)
            log.error(f"the run in {run_dir} failed: {line}; the sweep goes on with its other jobs and ends with "
                      f"this error", exc_info=not known)
        raise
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
    keys = {override_key(arg) for arg in extra} | {"hydra.run.dir"}
    return [*(arg for arg in OmegaConf.load(saved) if override_key(arg) not in keys), *extra, f"hydra.run.dir={run_dir}"]


def preflight(argv: list[str]) -> str | None:
    """Compose and validate every job of the command line (each point of a sweep) and, for a
    single run, look in its directory; returns the line to stop with where that run is complete.
    A flag other than -m (--help, --cfg, ...) is Hydra's to answer."""
    flags = [arg for arg in argv if arg.startswith("-")]
    if any(flag not in SWEEP for flag in flags):
        return None
    parsed = OverridesParser.create().parse_overrides([arg for arg in argv if arg not in SWEEP])
    # a sweep's jobs: each combination of its sweep overrides' values, in the order Hydra's basic sweeper runs them
    values = [[f"{o.get_key_element()}={v}" for v in o.sweep_string_iterator()] if flags and o.is_sweep_override() else [o.input_line]
              for o in parsed]
    for job in itertools.product(*values):
        cfg = compose_config(*job, hydra=True)
        run_dir = Path(cfg.hydra.run.dir)
        with open_dict(cfg):
            del cfg["hydra"]
        validate(cfg)
        if not flags and run_is_complete(cfg, run_dir):
            return f"the run in {run_dir} is complete: nothing to do"
    return None


def interrupted(interrupt: KeyboardInterrupt, sweep: bool, launched: bool) -> str:
    """What an interrupt left behind, and how to go on."""
    run_dir = getattr(interrupt, "run_dir", None)
    if sweep and launched:
        return "interrupted: each job keeps its last checkpoint; resume the sweep with the same command and the same hydra.sweep.dir"
    if run_dir is None:
        return "interrupted before the run started: nothing was written"
    kept = "the last complete checkpoint is in" if (run_dir / CHECKPOINT).exists() else "no checkpoint yet in"
    return f"interrupted: {kept} {run_dir}; resume with hydra.run.dir={run_dir}"


def train(argv: list[str] | None = None) -> int:
    """The ``adhoc-train`` command (and ``python train.py``): one run, or a sweep with -m.
    Returns the exit status: 0, 1 for a refusal (one line), 130 for Ctrl-C, 143 for SIGTERM."""
    argv = list(sys.argv[1:] if argv is None else argv)
    sweep, launched = any(arg in SWEEP for arg in argv), False
    hold_interrupt()  # until torch has loaded (a single run) or the sweep's launcher starts
    try:
        argv = quote_group_values(resume_arguments(argv))
        done = preflight(argv)
        if done:
            print(done)
            return 0
        release_interrupt()  # one pressed during the checks stops here, before anything is written
        if not sweep:
            hold_interrupt()
        os.environ.setdefault("HYDRA_FULL_ERROR", "1")  # Hydra's errors come here, not as its own traceback
        if sweep:  # an interrupted parallel sweep's worker semaphores are cleaned up, not worth a warning
            os.environ.setdefault("PYTHONWARNINGS", "ignore:resource_tracker:UserWarning")
        launched, sys.argv = True, [sys.argv[0], *argv]
        run_job()
        return 0
    except BaseException as error:
        interrupt = interrupt_behind(error)
        if interrupt is not None:
            print(interrupted(interrupt, sweep, launched), file=sys.stderr)
            return 143 if isinstance(interrupt, Terminated) else 130
        if isinstance(error, OSError) and error.filename:  # a run directory that cannot be made or written
            error = ConfigError(f"{error.filename} cannot be written: {error.strerror}")
        if not isinstance(error, (ConfigError, CheckpointError, HydraException)):
            raise
        print(f"error: {refusal(error) if isinstance(error, HydraException) else error}", file=sys.stderr)
        return 1
    finally:
        with suppress(KeyboardInterrupt):
            release_interrupt()


if __name__ == "__main__":
    sys.exit(train())
