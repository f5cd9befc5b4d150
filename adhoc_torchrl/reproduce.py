"""The thesis's whole table in one command: every agent with both teams on the three
world sizes, evaluated after 1, 50 and 200 training episodes, then its report.

    python -m adhoc_torchrl.reproduce [--jobs 2] [--runs outputs/thesis-table] [--out results/thesis-table]
                                      [--agents ...] [--teams ...] [--sizes ...] [override ...]

The table is one Hydra sweep (``adhoc-train -m``; with ``--jobs`` above 1 the joblib
launcher runs that many jobs side by side, one torch thread each) in the ``--runs``
directory, its log in ``<runs>/sweep.log``. While it runs, a line every ``--every``
seconds says how many jobs are complete, where the running ones are and about how long
the rest will take. Running the same command again continues: complete jobs are
skipped, the others resume from their last checkpoint (an evaluation from its last
snapshot). Once every job is complete it writes to ``--out`` the report (``report.md``,
``report.csv``, the charts), each run's ``results.json``, resolved ``config.yaml`` and
``train.log``, and ``table.json``: the command, seed, wall time (summed over the
sessions it ran in) and the machine. Overrides (``key=value``) go to every job, so
``eval.episodes=10 planner.playouts=50`` makes a quick rehearsal of the whole thing.
"""
from __future__ import annotations

import argparse
import itertools
import json
import os
import platform
import shlex
import signal
import subprocess
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

from adhoc_torchrl.experiment.config import available_cores
from adhoc_torchrl.experiment.signals import Terminated, sigterm_as_interrupt

AGENTS = ("mcts", "plastic_nn", "dqn", "plastic", "random", "handcoded")  # the costliest first
TEAMS = ("greedy", "aware")
SIZES = (20, 10, 5)

# Minutes per job from bench/protocol.py on a 2-core machine (greedy, aware), before the
# planner's bf16 networks: only their ratios matter, the estimate rescales them by how
# long the finished work took.
EXPECTED_MINUTES = {
    ("mcts", 5): (1.7, 4.4), ("mcts", 10): (77.3, 32.4), ("mcts", 20): (101.4, 42.9),
    ("plastic_nn", 5): (2.4, 2.2), ("plastic_nn", 10): (17.6, 6.0), ("plastic_nn", 20): (27.1, 16.1),
    ("dqn", 5): (0.3, 1.1), ("dqn", 10): (2.9, 3.6), ("dqn", 20): (6.7, 6.9),
    ("plastic", 5): (0.1, 0.3), ("plastic", 10): (0.4, 1.6), ("plastic", 20): (1.4, 3.4),
}
START_MINUTES = 0.1  # a job's start-up, whatever it runs
TRAINING_SHARE = 0.3  # of a learning job's time; its evaluations share the rest
FINISHED_SECONDS = 10.0  # how often the monitor looks for finished jobs (a glob and a read per job)


class Job:
    """One cell of the table: an (agent, team, world) run in the sweep."""

    def __init__(self, agent: str, team: str, size: int):
        self.agent, self.team, self.size = agent, team, size
        learned = EXPECTED_MINUTES.get((agent, size), (0.0, 0.0))[TEAMS.index(team) if team in TEAMS else 0]
        self.expected = START_MINUTES + learned

    @property
    def name(self) -> str:
        return f"{self.agent} {self.team} {self.size}"

    def directory(self, runs: Path) -> Path | None:
        """The job's run directory (``<num>_<agent>_<team>_<size>``), once Hydra made it."""
        found = sorted(runs.glob(f"*_{self.agent}_{self.team}_{self.size}"))
        return found[0] if found else None

    def progress(self, runs: Path) -> dict | None:
        run_dir = self.directory(runs)
        try:
            return json.loads((run_dir / "progress.json").read_text()) if run_dir else None
        except (OSError, ValueError):  # not written yet, or being replaced
            return None

    def done_fraction(self, progress: dict | None) -> float:
        """How much of the job is done, as a share of its expected time."""
        if progress is None:
            return 0.0
        if progress["complete"]:
            return 1.0
        evaluated = len(progress["evaluated"])
        under_way = progress.get("evaluating")
        if under_way:  # half by the episodes ended, half by the steps played
            evaluated += 0.5 * (under_way["ended"] / under_way["episodes"] + under_way["step"] / under_way["max_steps"])
        evaluated /= max(len(progress["schedule"]), 1)
        trained = progress["episode"] / max(progress["episodes"], 1)
        return TRAINING_SHARE * trained + (1 - TRAINING_SHARE) * evaluated


def sweep_command(args: argparse.Namespace) -> list[str]:
    """The sweep, as ``adhoc-train -m`` takes it; agents vary slowest, so the costliest
    jobs start first."""
    command = [
        sys.executable, "-m", "adhoc_torchrl.cli", "-m",
        f"agent={','.join(args.agents)}", f"world={','.join(map(str, args.sizes))}", f"team={','.join(args.teams)}",
        f"seed={args.seed}", f"hydra.sweep.dir={args.runs}",
    ]
    if args.jobs > 1:
        command += ["hydra/launcher=parallel", f"hydra.launcher.n_jobs={args.jobs}"]
    return command + list(args.overrides)


class Sessions:
    """The wall time of every session this table ran in (``<runs>/reproduce.json``),
    kept up to date while it runs, so that a session that is killed still counts."""

    def __init__(self, runs: Path, command: str):
        self.path = runs / "reproduce.json"
        self.state = json.loads(self.path.read_text()) if self.path.exists() else {"command": command, "sessions": []}
        self.state["sessions"].append({"started": datetime.now(timezone.utc).isoformat(timespec="seconds"), "seconds": 0.0})
        self.began = time.monotonic()

    def tick(self) -> None:
        self.state["sessions"][-1]["seconds"] = round(time.monotonic() - self.began, 1)
        tmp = self.path.with_suffix(".tmp")
        tmp.write_text(json.dumps(self.state, indent=2))
        os.replace(tmp, self.path)

    @property
    def seconds(self) -> float:
        return sum(s["seconds"] for s in self.state["sessions"])


def where(progress: dict) -> str:
    """A running job's place: its episode and evaluations, or the evaluation under way."""
    under_way = progress.get("evaluating")
    if under_way:
        return (f"evaluating after {under_way['after_episodes']}: step {under_way['step']}, "
                f"{under_way['ended']}/{under_way['episodes']} episodes ended")
    return f"episode {progress['episode']}/{progress['episodes']}, evaluated {len(progress['evaluated'])}/{len(progress['schedule'])}"


def clock(seconds: float) -> str:
    minutes = int(round(seconds / 60))
    return f"{minutes // 60}:{minutes % 60:02d}"


class Monitor:
    """Status lines: jobs complete, the running ones, and an estimate of the time left
    from the expected minutes rescaled by this session's pace."""

    def __init__(self, jobs: list[Job], runs: Path):
        self.jobs, self.runs = jobs, runs
        self.total = sum(j.expected for j in jobs)
        self.reported: set[str] = set()
        self.began = time.monotonic()
        self.done_at_start = self.done_work()
        self.reported = {j.name for j in jobs if j.done_fraction(j.progress(runs)) == 1.0}

    def done_work(self) -> float:
        return sum(j.expected * j.done_fraction(j.progress(self.runs)) for j in self.jobs)

    def line(self) -> str:
        states = [(j, j.progress(self.runs)) for j in self.jobs]
        complete = [j for j, p in states if j.done_fraction(p) == 1.0]
        running = [f"{j.name} ({where(p)})" for j, p in states if p is not None and not p["complete"]]
        done, elapsed = self.done_work(), time.monotonic() - self.began
        pace = (done - self.done_at_start) / elapsed if elapsed > 0 else 0.0
        left = f"about {clock((self.total - done) / pace)} left" if pace > 0 else "time left: estimating"
        if len(complete) == len(self.jobs):
            return f"[{clock(elapsed)}] {len(complete)}/{len(self.jobs)} jobs complete"
        return (f"[{clock(elapsed)}] {len(complete)}/{len(self.jobs)} jobs complete; "
                f"running: {', '.join(running) or 'starting'}; {left}")

    def finished_since(self) -> list[str]:
        """A line per job completed since the last call, with its scores."""
        lines = []
        for job in self.jobs:
            if job.name in self.reported or job.done_fraction(job.progress(self.runs)) < 1.0:
                continue
            self.reported.add(job.name)
            results = json.loads((job.directory(self.runs) / "results.json").read_text())
            scores = " / ".join(f"{e['mean']:.1f}" for e in results["evaluations"])
            lines.append(f"done: {job.name}: {scores} steps to capture")
        return lines


def machine() -> dict:
    """What ran the table."""
    import torch

    cpu = platform.processor() or platform.machine()
    try:
        cpu = next(line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                   if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    try:
        kib = int(next(line.split()[1] for line in Path("/proc/meminfo").read_text().splitlines()
                       if line.startswith("MemTotal")))
        memory = f"{kib / 2**20:.0f} GiB"
    except (OSError, StopIteration):
        memory = None
    return {"cpu": cpu, "cores": available_cores(), "memory": memory, "os": platform.platform(),
            "python": platform.python_version(), "torch": torch.__version__}


def publish(args: argparse.Namespace, jobs: list[Job], sessions: Sessions, command: str) -> None:
    """The report, every run's results and resolved config, and ``table.json``, in ``--out``."""
    from omegaconf import OmegaConf

    from adhoc_torchrl.experiment import report

    out: Path = args.out
    (out / "runs").mkdir(parents=True, exist_ok=True)
    for job in jobs:
        run_dir = job.directory(args.runs)
        results = json.loads((run_dir / "results.json").read_text())
        target = out / "runs" / run_dir.name
        target.mkdir(exist_ok=True)
        (target / "results.json").write_text(json.dumps(results, indent=2))
        (target / "config.yaml").write_text(OmegaConf.to_yaml(OmegaConf.create(results["config"])))
        if (run_dir / "train.log").exists():
            (target / "train.log").write_text((run_dir / "train.log").read_text())
    if report.main([str(out / "runs"), "--out", str(out)]) != 0:
        raise SystemExit("error: the report could not be written")
    table = {
        "command": command,
        "seed": args.seed,
        "jobs_side_by_side": args.jobs,
        "overrides": list(args.overrides),
        "wall_seconds": round(sessions.seconds, 1),
        "sessions": sessions.state["sessions"],
        "machine": machine(),
        "code": _commit(),
    }
    (out / "table.json").write_text(json.dumps(table, indent=2) + "\n")
    print(f"wall time {clock(sessions.seconds)} over {len(sessions.state['sessions'])} session(s); wrote {out}")


def _commit() -> str | None:
    """The checkout's commit, if this runs from a git checkout."""
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                              cwd=Path(__file__).resolve().parent, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return head.stdout.strip() if head.returncode == 0 else None


def parse(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m adhoc_torchrl.reproduce", description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=available_cores(), help="jobs side by side (default: the cores)")
    parser.add_argument("--runs", type=Path, default=Path("outputs/thesis-table"), help="the sweep directory")
    parser.add_argument("--out", type=Path, default=Path("results/thesis-table"), help="where the report goes")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--agents", nargs="+", default=list(AGENTS))
    parser.add_argument("--teams", nargs="+", default=list(TEAMS))
    parser.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    parser.add_argument("--every", type=float, default=60.0, help="seconds between status lines")
    parser.add_argument("overrides", nargs="*", help="key=value settings for every job")
    args = parser.parse_args(argv)
    if args.jobs < 1:
        parser.error(f"--jobs={args.jobs} is invalid: must be an integer >= 1")
    bad = [o for o in args.overrides if "=" not in o or o.startswith(("agent=", "team=", "world=", "seed=", "hydra."))]
    if bad:
        parser.error(f"override {bad[0]!r} is invalid: give key=value settings; the agents, teams, sizes and seed "
                     "have their own options, and the directories are --runs and --out")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse(argv)
    args.runs.mkdir(parents=True, exist_ok=True)
    command = shlex.join(["python", "-m", "adhoc_torchrl.reproduce", *(sys.argv[1:] if argv is None else argv)])
    jobs = [Job(a, t, s) for a, s, t in itertools.product(args.agents, args.sizes, args.teams)]
    sessions = Sessions(args.runs, command)
    monitor = Monitor(jobs, args.runs)
    print(f"{len(jobs)} jobs, {args.jobs} side by side, in {args.runs} (log: {args.runs / 'sweep.log'}); "
          f"{len(monitor.reported)} already complete", flush=True)
    with open(args.runs / "sweep.log", "ab") as log:
        sweep = subprocess.Popen(sweep_command(args), stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        with sigterm_as_interrupt():
            watch(sweep, monitor, sessions, args.every)
    except KeyboardInterrupt as interrupt:
        os.killpg(sweep.pid, signal.SIGTERM)  # every job stops as on a cluster's pre-emption; checkpoints are kept
        try:
            sweep.wait(timeout=120)
        except subprocess.TimeoutExpired:
            os.killpg(sweep.pid, signal.SIGKILL)
        sessions.tick()
        print(f"interrupted: run the same command again to continue ({monitor.line()})", file=sys.stderr)
        return 143 if isinstance(interrupt, Terminated) else 130
    sessions.tick()
    for line in monitor.finished_since():
        print(line, flush=True)
    incomplete = [j.name for j in jobs if j.done_fraction(j.progress(args.runs)) < 1.0]
    if sweep.returncode != 0 or incomplete:
        tail = (args.runs / "sweep.log").read_text(errors="replace").strip().splitlines()[-5:]
        print(f"error: the sweep stopped (exit {sweep.returncode}) with {len(incomplete)} jobs incomplete; "
              f"the end of {args.runs / 'sweep.log'}:\n  " + "\n  ".join(tail), file=sys.stderr)
        return sweep.returncode or 1
    publish(args, jobs, sessions, command)
    return 0


def watch(sweep: subprocess.Popen, monitor: Monitor, sessions: Sessions, every: float) -> None:
    """Until the sweep ends: each job's scores as it completes, a status line every ``every`` seconds."""
    next_line = time.monotonic() + every
    next_look = 0.0  # every job's progress.json is read at most every FINISHED_SECONDS
    while sweep.poll() is None:
        time.sleep(min(1.0, every))
        if time.monotonic() >= next_look:
            for line in monitor.finished_since():
                print(line, flush=True)
            next_look = time.monotonic() + min(FINISHED_SECONDS, every)
        if time.monotonic() >= next_line:
            sessions.tick()
            print(monitor.line(), flush=True)
            next_line += every


def cli() -> None:
    """The ``adhoc-reproduce`` command."""
    sys.exit(main())


if __name__ == "__main__":
    cli()
