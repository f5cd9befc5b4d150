"""How much faster do the table's longest jobs run than at an earlier commit, on this machine?

Runs each job (``mcts`` with greedy teammates at 10x10 and 20x20 by default, the two that
bound the thesis table) at the commit ``--before`` (checked out into a temporary git
worktree) and at this checkout, alternating ``--repeats`` times so that both meet the
same load, and prints their wall times and the ratio. Each side takes its own overrides:
the before side the precision it ran the table with, this side the one the several-seeds
table pins.

A whole job takes hours, so each runs a shortened protocol (``--protocol``): one training
episode, then one evaluation of 100 episodes, every episode capped at 100 steps. That is
the shape of the evaluation after one training episode, the phase that took most of those
jobs' time in the one-seed table (43 of 115 minutes at 20x20, 35 of 77 at 10x10), each
step a full 1000-playout search over barely trained models.

    PYTHONPATH=. python bench/table_jobs.py --before 92ff5ab [--repeats 2] [--jobs "agent=mcts team=greedy world=10" ...]
"""
from __future__ import annotations

import argparse
import os
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from adhoc_torchrl.machine import machine_line

REPO = Path(__file__).resolve().parent.parent
JOBS = ["agent=mcts team=greedy world=20", "agent=mcts team=greedy world=10"]
PROTOCOL = "train.evaluate_after=[1] world.max_steps=100 eval.episodes=100 threads=1"


def run_job(checkout: Path, job: str, overrides: str, run_dir: Path) -> float:
    """Wall seconds of ``train.py`` in ``checkout`` (its own package first on the path)."""
    command = [sys.executable, "train.py", *shlex.split(job), *shlex.split(overrides), f"hydra.run.dir={run_dir}"]
    began = time.perf_counter()
    done = subprocess.run(command, cwd=checkout, env={**os.environ, "PYTHONPATH": str(checkout), "HYDRA_FULL_ERROR": "1"},
                          capture_output=True, text=True)  # the full error: its last line names the cause
    seconds = time.perf_counter() - began
    if done.returncode != 0:
        raise SystemExit(f"error: {shlex.join(command)} in {checkout} failed: {done.stderr.strip().splitlines()[-1:]}")
    return seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", required=True, help="the earlier commit")
    parser.add_argument("--before-overrides", default="planner.precision=bf16", help="the earlier side's settings")
    parser.add_argument("--after-overrides", default="planner.precision=fp32", help="this checkout's settings")
    parser.add_argument("--protocol", default=PROTOCOL, help="the shortened protocol, for both sides")
    parser.add_argument("--jobs", nargs="+", default=JOBS)
    parser.add_argument("--repeats", type=int, default=1)
    args = parser.parse_args()
    print(machine_line())
    print(f"protocol: {args.protocol}; before {args.before} with {args.before_overrides}; after with {args.after_overrides}")
    with tempfile.TemporaryDirectory() as tmp:
        before = Path(tmp) / "before"
        subprocess.run(["git", "worktree", "add", "--detach", "-q", str(before), args.before], cwd=REPO, check=True)
        # the package's configs as an install places them (adhoc_torchrl.conf); an editable
        # install would map that name to this checkout's conf/
        (before / "adhoc_torchrl" / "conf").symlink_to(before / "conf")
        try:
            times: dict[tuple[str, str], list[float]] = {}
            for repeat in range(args.repeats):
                for number, job in enumerate(args.jobs):
                    for side, checkout, overrides in (("before", before, args.before_overrides),
                                                      ("after", REPO, args.after_overrides)):
                        run_dir = Path(tmp) / f"{side}_{repeat}_{number}"
                        seconds = run_job(checkout, job, f"{args.protocol} {overrides}", run_dir)
                        times.setdefault((job, side), []).append(seconds)
                        print(f"  {side:6s} {job}: {seconds:.1f} s", flush=True)
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(before)], cwd=REPO, check=False)
    print("job | before s | after s | before / after")
    for job in args.jobs:
        b, a = (min(times[(job, side)]) for side in ("before", "after"))
        print(f"{job} | {b:.1f} | {a:.1f} | {b / a:.2f}")


if __name__ == "__main__":
    main()
