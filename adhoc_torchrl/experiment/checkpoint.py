"""Run checkpoints: atomic writes, reading one back with one-line errors, and the
interrupts a run stops at, keeping its last one.

A run's ``checkpoint.pt`` holds everything that moves (models, optimisers,
replay buffer, every random stream, the episode counter) and the resolved
config it belongs to, so a resumed run finishes with the numbers an
uninterrupted one gives, and a checkpoint of another config is refused.
SIGTERM (a cluster's pre-emption) stops a run the way Ctrl-C does; the exit
code tells them apart (130 for SIGINT, 143 for SIGTERM).
"""
from __future__ import annotations

import json
import os
import signal
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, BinaryIO, Callable, Iterator

from adhoc_torchrl.experiment.schedule import schedule

CHECKPOINT = "checkpoint.pt"
RESULTS = "results.json"  # the run's scores and resolved config, rewritten at every evaluation
PROGRESS = "progress.json"  # how far the run is, rewritten at every checkpoint
UNFINISHED_EVALUATION = "evaluation.pt"  # an evaluation part-way, kept every protocol.SNAPSHOT_SECONDS
RUN_FORMAT = "adhoc_torchrl.run"


class CheckpointError(RuntimeError):
    """A checkpoint that is unreadable or belongs to another config; the message is one line."""


class Terminated(KeyboardInterrupt):
    """SIGTERM (a cluster's pre-emption): stops the run like Ctrl-C, told apart by its exit code."""


_PENDING: list[KeyboardInterrupt] = []  # the interrupt of a signal received inside sigterm_as_interrupt


@contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """Let SIGTERM stop the run like Ctrl-C does (from the main thread, the only one that may).

    Both signals' interrupts are also kept for ``raise_pending``: one that lands inside a
    ctypes callback (numba's compiler calls back into Python while it builds the fused
    step's kernels) is dropped there, and the run would go on. Python would also print it
    as an "exception ignored" traceback; since it is raised again at the next safe point,
    it is not printed."""

    def interrupt(signum, frame):
        _PENDING.append(Terminated() if signum == signal.SIGTERM else KeyboardInterrupt())
        raise _PENDING[-1]

    def unraisable(report: Any) -> None:
        if not any(report.exc_value is pending for pending in _PENDING):
            previous_hook(report)

    main = threading.current_thread() is threading.main_thread()
    # a SIGINT ignored (a background job of a script) stays ignored
    caught = [signal.SIGTERM] + ([signal.SIGINT] if signal.getsignal(signal.SIGINT) is not signal.SIG_IGN else [])
    previous = {s: signal.signal(s, interrupt) for s in caught} if main else {}
    previous_hook, sys.unraisablehook = sys.unraisablehook, unraisable
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        sys.unraisablehook = previous_hook
        _PENDING.clear()


def raise_pending() -> None:
    """Raise the interrupt of a signal received earlier, where it was dropped on the way: at
    a point the run calls often (each checkpoint, each evaluation step), so that it still
    stops soon."""
    if _PENDING:
        raise _PENDING[0]


def interrupt_behind(error: BaseException) -> KeyboardInterrupt | None:
    """The Ctrl-C (or SIGTERM) that is ``error`` or lies behind it, if any: code interrupted
    mid-way can fail in its own clean-up (Hydra's config reader: an unbound local)."""
    seen: set[int] = set()
    while error is not None and id(error) not in seen and not isinstance(error, KeyboardInterrupt):
        seen.add(id(error))
        error = error.__cause__ or error.__context__
    return error if isinstance(error, KeyboardInterrupt) else None


def reraise_interrupt(error: BaseException) -> None:
    """Raise the interrupt behind ``error``, if any (at a broad ``except``)."""
    interrupt = interrupt_behind(error)
    if interrupt is not None:
        raise interrupt from None


def write_atomic(path: Path, write: Callable[[BinaryIO], None]) -> None:
    """Write through a temporary file, flushed to disk, then rename: a reader (or a
    resumed run) never sees half a file."""
    tmp = path.with_suffix(path.suffix + ".tmp")
    with open(tmp, "wb") as f:
        write(f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def write_json_atomic(path: Path, payload: dict) -> None:
    write_atomic(path, lambda f: f.write(json.dumps(payload, indent=2).encode()))


def mark_failed(run_dir: Path, error: str) -> None:
    """Add the error a sweep's job stopped with, and when, to its ``progress.json`` (``failed``):
    Hydra keeps a failed job's error until every job of the sweep has run, so this is
    how a watcher learns of it at once. A resumed run's first ``progress.json`` drops it."""
    path = run_dir / PROGRESS
    try:
        progress = json.loads(path.read_text())
    except (OSError, ValueError):  # it failed before its first checkpoint
        return
    write_json_atomic(path, {**progress, "failed": {"error": error, "at": time.time()}})


def save_atomic(path: Path, payload: dict) -> None:
    import torch

    write_atomic(path, lambda f: torch.save(payload, f))


def flat_config(config: dict) -> dict[str, float | int | str | bool]:
    """A nested config as one flat dict of scalars (``a.b.c`` keys), as TensorBoard's
    HParams tab takes it and as checkpoints are compared."""
    flat: dict = {}

    def walk(node: dict, prefix: str) -> None:
        for key, value in node.items():
            if isinstance(value, dict):
                walk(value, f"{prefix}{key}.")
            else:
                flat[f"{prefix}{key}"] = value if isinstance(value, (int, float, str, bool)) else str(value)

    walk(config, "")
    return flat


# settings that change no number the run has produced (eval.truth_*: only the measures of later checkpoints)
FREE_ON_RESUME = ("threads", "logger.", "eval.truth_")


def config_changes(saved: dict, config: dict) -> list[str]:
    """The keys that keep a run of ``saved`` from going on as a run of ``config``: every
    difference but the free ones, a setting the saved run's code did not have yet, at its
    default (a new setting's default keeps the numbers the code gave before it), and an
    ``evaluate_after`` that only adds checkpoints after the saved ones (the run then goes
    on to them)."""
    from adhoc_torchrl.experiment.config import setting_fields

    fields = setting_fields()

    def at_default(key: str, value: Any) -> bool:
        f = fields.get(key)
        return f is not None and value == (f.default_factory() if callable(f.default_factory) else f.default)

    before, after = flat_config(saved), flat_config(config)
    differ = sorted(k for k in before.keys() | after.keys() if before.get(k) != after.get(k)
                    and not k.startswith(FREE_ON_RESUME) and not (k not in before and at_default(k, after[k])))
    old, new = schedule(saved["train"]["evaluate_after"]), schedule(config["train"]["evaluate_after"])
    if "train.evaluate_after" in differ and new[: len(old)] == old:
        differ.remove("train.evaluate_after")
    return differ


def load_run_checkpoint(path: Path, config: dict) -> dict[str, Any]:
    """The state saved at ``path`` by a run that ``config`` (a resolved config dict) may
    go on with; ``CheckpointError`` names the first setting that forbids it."""
    import torch  # here, not at the top: the command line checks configs without torch

    try:
        state = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as error:  # damaged files raise several types
        reraise_interrupt(error)
        reason = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise CheckpointError(f"checkpoint {path} is corrupt or truncated: {reason}") from None
    if not isinstance(state, dict) or state.get("format") != RUN_FORMAT:
        raise CheckpointError(f"checkpoint {path} is not a run checkpoint of this project")
    refuse_other_config(f"checkpoint {path}", state["config"], config)
    return state


def refuse_other_config(what: str, saved: dict, config: dict) -> None:
    """``CheckpointError`` naming the first setting that keeps ``what`` (a run saved with
    ``saved``) from going on as a run of ``config``; nothing where none does."""
    differ = config_changes(saved, config)
    if differ:
        key = differ[0]
        raise CheckpointError(f"{what} belongs to another config: {key}={flat_config(saved).get(key)!r} there, "
                              f"{flat_config(config).get(key)!r} here")


def evaluated(evaluations: list[dict]) -> list[int]:
    return [e["after_episodes"] for e in evaluations]


def run_is_complete(cfg, run_dir: Path) -> bool:
    """Whether ``run_dir`` holds a complete run of ``cfg`` (True), or nothing or a run of
    ``cfg`` to resume (False); a run of another config raises ``CheckpointError``.
    Cheap: it builds nothing, so a refused resume can be told before anything is written.
    A complete run's checkpoint may be deleted (it is the run's largest file, and only a
    resume needs it): its ``results.json``, which holds the resolved config, then tells."""
    from omegaconf import OmegaConf

    config = OmegaConf.to_container(cfg, resolve=True)
    checkpoint = run_dir / CHECKPOINT
    if checkpoint.exists():
        state = load_run_checkpoint(checkpoint, config)
        return evaluated(state["evaluations"]) == schedule(cfg.train.evaluate_after)
    results = run_dir / RESULTS
    if not results.exists():
        return False
    try:
        saved = json.loads(results.read_text())
        done, saved_config = evaluated(saved["evaluations"]), saved["config"]
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise CheckpointError(f"{results} is unreadable and the run has no checkpoint: {type(error).__name__}") from None
    refuse_other_config(str(results), saved_config, config)
    if done != schedule(cfg.train.evaluate_after):
        raise CheckpointError(f"{results} is of a run that stopped after {done} and has no checkpoint to resume from: "
                              f"move the directory away to run it again")
    return True
