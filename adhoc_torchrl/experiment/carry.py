"""Carry a sweep to the next machine: each complete run's small files, and each unfinished run's
checkpoint, so that the same command there runs only what is left.

A table of several seeds outlives a session's machine. ``python -m adhoc_torchrl.experiment.carry
RUNS OUT`` reads every run directory of the sweep directory RUNS and writes

- ``OUT/runs/<run>/`` for each complete run: ``results.json``, ``progress.json``, ``train.log``
  and ``.hydra/``, the files the report and a resumed sweep read (a complete run needs no
  checkpoint);
- ``OUT/in-progress/<run>/`` for each unfinished run with a checkpoint: the same files as it
  has them, with ``checkpoint.pt``, the snapshot of an evaluation under way
  (``evaluation.pt``) and its TensorBoard events; and ``OUT/in-progress/reproduce.json``, the
  table's sessions so far. ``--in-progress NAME`` names that folder otherwise, for two
  sweeps run side by side in sweep directories of their own and carried to the same OUT.

A complete run already in ``OUT/runs/`` with the same ``results.json`` is left as it is. A run
that completed since the last carry leaves ``in-progress/``; runs that RUNS does not
hold are left as they are, so carrying from a machine that has only part of a table loses
nothing. Each run is written beside its old copy and swapped in whole, so an interrupted
carry leaves the previous one. On the next machine, copying ``OUT/runs/*`` and
``OUT/in-progress/*`` into the ``--runs`` directory restores the sweep.
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
from dataclasses import dataclass, field
from pathlib import Path

from adhoc_torchrl.experiment.checkpoint import CHECKPOINT, PROGRESS, RESULTS, UNFINISHED_EVALUATION
from adhoc_torchrl.experiment.reproduce import SESSIONS

COMPLETE_FILES = (RESULTS, PROGRESS, "train.log", ".hydra")
UNFINISHED_FILES = (*COMPLETE_FILES, CHECKPOINT, UNFINISHED_EVALUATION, "tensorboard")
COMPLETE, UNFINISHED = "runs", "in-progress"


@dataclass
class Carried:
    """What one carry wrote: the runs copied (new or changed), those already there unchanged,
    the unfinished ones with how far each stood, and runs with nothing to carry."""

    complete: list[str] = field(default_factory=list)
    unchanged: list[str] = field(default_factory=list)
    unfinished: dict[str, str] = field(default_factory=dict)
    nothing: list[str] = field(default_factory=list)

    def line(self) -> str:
        lines = [f"carried {len(self.complete) + len(self.unchanged)} complete ({len(self.complete)} new or changed), "
                 f"{len(self.unfinished)} unfinished"]
        lines += [f"  {name}: {where}" for name, where in sorted(self.unfinished.items())]
        if self.nothing:
            lines.append(f"not carried, no checkpoint yet: {', '.join(sorted(self.nothing))}")
        return "\n".join(lines)


def run_directories(runs: Path) -> list[Path]:
    """The sweep's run directories: those that hold a ``progress.json``."""
    return sorted(p for p in runs.iterdir() if p.is_dir() and (p / PROGRESS).is_file())


def replace_whole(source: Path, names: tuple[str, ...], target: Path) -> None:
    """``target`` becomes a directory holding ``source``'s files of ``names`` that exist; the old
    one is removed only once the new one is complete."""
    fresh = target.with_name(f".{target.name}.carrying")
    shutil.rmtree(fresh, ignore_errors=True)
    fresh.mkdir(parents=True)
    for name in names:
        path = source / name
        if path.is_dir():
            shutil.copytree(path, fresh / name)
        elif path.is_file():
            shutil.copy2(path, fresh / name)
    old = target.with_name(f".{target.name}.old")
    if target.exists():
        target.rename(old)
    fresh.rename(target)
    shutil.rmtree(old, ignore_errors=True)


def same_results(source: Path, target: Path) -> bool:
    """Whether ``target`` already holds ``source``'s complete run. Its ``results.json`` tells:
    a sweep run again rewrites a complete run's ``.hydra/`` and adds a line to its log
    without changing the run, and the copy made when it completed is the one to keep."""
    return (target / RESULTS).is_file() and (target / RESULTS).read_bytes() == (source / RESULTS).read_bytes()


def where(progress: dict) -> str:
    """How far an unfinished run stood, from its ``progress.json``."""
    evaluated = ", ".join(str(e) for e in progress["evaluated"]) or "none"
    under_way = progress.get("evaluating")
    during = (f", evaluating after {under_way['after_episodes']} (step {under_way['step']}, {under_way['ended']} of "
              f"{under_way['episodes']} episodes ended)" if under_way else "")
    return f"episode {progress['episode']} of {progress['episodes']}, evaluated after {evaluated}{during}"


def carry(runs: Path, out: Path, in_progress: str = UNFINISHED) -> Carried:
    """Copy ``runs``'s complete runs to ``out/runs`` and its unfinished ones to ``out/<in_progress>``."""
    carried = Carried()
    for run_dir in run_directories(runs):
        progress = json.loads((run_dir / PROGRESS).read_text())
        complete_target, unfinished_target = out / COMPLETE / run_dir.name, out / in_progress / run_dir.name
        if progress["complete"] and (run_dir / RESULTS).is_file():
            if same_results(run_dir, complete_target):
                carried.unchanged.append(run_dir.name)
            else:
                replace_whole(run_dir, COMPLETE_FILES, complete_target)
                carried.complete.append(run_dir.name)
            shutil.rmtree(unfinished_target, ignore_errors=True)
        elif (run_dir / CHECKPOINT).is_file():
            replace_whole(run_dir, UNFINISHED_FILES, unfinished_target)
            carried.unfinished[run_dir.name] = where(progress)
        else:
            carried.nothing.append(run_dir.name)
    if (runs / SESSIONS).is_file():
        (out / in_progress).mkdir(parents=True, exist_ok=True)
        shutil.copy2(runs / SESSIONS, out / in_progress / SESSIONS)
    return carried


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m adhoc_torchrl.experiment.carry", description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", type=Path, help="the sweep directory (adhoc-reproduce's --runs)")
    parser.add_argument("out", type=Path, help="where the carried runs go (runs/ and in-progress/ under it)")
    parser.add_argument("--in-progress", default=UNFINISHED, metavar="NAME",
                        help=f"the folder under OUT for the unfinished runs (default {UNFINISHED})")
    args = parser.parse_args(argv)
    if not args.runs.is_dir():
        print(f"error: {args.runs} is not a directory: give the sweep directory (adhoc-reproduce's --runs)",
              file=sys.stderr)
        return 2
    if not run_directories(args.runs):
        print(f"error: {args.runs} holds no run (no directory with a {PROGRESS}): give the sweep directory "
              f"(adhoc-reproduce's --runs)", file=sys.stderr)
        return 2
    if args.out.resolve() == args.runs.resolve():
        print(f"error: out={args.out} is the sweep directory itself: give another directory", file=sys.stderr)
        return 2
    if args.in_progress in (COMPLETE, "", ".", "..") or "/" in args.in_progress:
        print(f"error: --in-progress={args.in_progress} is invalid: must be a folder name other than {COMPLETE}",
              file=sys.stderr)
        return 2
    print(carry(args.runs, args.out, args.in_progress).line())
    return 0


if __name__ == "__main__":
    sys.exit(main())
