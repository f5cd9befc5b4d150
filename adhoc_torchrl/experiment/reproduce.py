"""The thesis's whole table in one command: every agent with both teams on the three
world sizes, evaluated after 1, 50 and 200 training episodes, then its report.

    adhoc-reproduce [--jobs 2] [--runs outputs/thesis-table] [--out results/thesis-table]
                    [--agents ...] [--teams ...] [--sizes ...]
                    [--seed N | --seeds N ...] [--seeds-at SIZE=COUNT ...] [--one-seed AGENT ...]
                    [--curve-checkpoints EPISODES ... [--curve-agents ...] [--curve-sizes ...]]
                    [override ...]

(or ``python -m adhoc_torchrl.experiment.reproduce``).

The table is one Hydra sweep (``adhoc-train -m``; with ``--jobs`` above 1 the joblib
launcher runs that many jobs side by side, one torch thread each) in the ``--runs``
directory, its log in ``<runs>/sweep.log``. With ``--seeds`` every job runs once per
training seed (``--seeds-at 20=3``: only the first three at 20x20; ``--one-seed plastic
random handcoded``: those agents, which learn nothing, with the first seed only), each
run's directory naming its seed; jobs with other seeds are sweeps of their own, run one
after another in the same directory, the costliest agents first. The evaluation start
states depend on ``eval.seed`` alone, so every seed and agent is scored on the same ones.
``--curve-checkpoints 10 25 100`` adds checkpoints for learning curves to the jobs of the
``--curve-agents`` at the ``--curve-sizes`` (sweeps of their own too).

While it runs, a line every ``--every`` seconds says how many jobs are complete, where
the running ones are and about how long each has left, extrapolated from its own
progress in this session, with each part of the job (its training to each checkpoint,
each evaluation) weighted by what it took the cell's complete seeds in the same
``--runs`` where they recorded it. Every option and override is checked, for every job, before
anything is written: a bad one is refused in one line. Running the same command again
continues: complete jobs are skipped, the others resume from their last checkpoint (an
evaluation from its last snapshot). Once every job is complete it writes to ``--out``
the report (``report.md``, ``report.csv``, the charts), each run's ``results.json``,
resolved ``config.yaml`` and ``train.log``, and ``table.json``: the command, the seeds,
every run's directory, the wall time (summed over the sessions it ran in) and the
machine. Overrides (``key=value``) go to every job, so
``eval.episodes=10 planner.playouts=50`` makes a quick rehearsal of the whole thing.
"""
from __future__ import annotations

import argparse
import itertools
import json
import os
import platform
import re
import shlex
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable

from adhoc_torchrl.cli import preflight
from adhoc_torchrl.experiment.checkpoint import PROGRESS, CheckpointError, Terminated, evaluated, sigterm_as_interrupt
from adhoc_torchrl.experiment.config import ConfigError, compose_config, group_options, override_key
from adhoc_torchrl.experiment.schedule import schedule
from adhoc_torchrl.machine import available_cores, machine_record

PROG = "python -m adhoc_torchrl.experiment.reproduce"
AGENTS = ("mcts", "mcts_plus", "mcts_true_team", "plastic_nn", "dqn", "plastic", "random", "handcoded")  # the costliest first
TEAMS = ("greedy", "aware")
SIZES = (20, 10, 5)
TRAINING_SHARE = 0.3  # the share of a learning job's progress its training stands for; its evaluations the rest
FINISHED_SECONDS = 10.0  # how often the monitor looks for finished jobs (a glob and a read per job)
OVERRIDE = re.compile(r"[~+]*[A-Za-z_][\w./-]*=")  # a Hydra override's start (``--seeds-at``'s SIZE=COUNT is not one)
# a run's directory in a table of seeds (``--seeds``); no job number, so that a job keeps its directory when the table
# grows (another agent or seed moves the job numbers of the sweeps)
SEEDED_SUBDIR = "${agent.name}_${team.name}_${world.size}_seed${seed}"


class Job:
    """One run of the table: an (agent, team, world) cell with one training seed. ``seed``
    is None in the table of one seed (``--seed``), whose run directories do not name it."""

    def __init__(self, agent: str, team: str, size: int, seed: int | None = None):
        self.agent, self.team, self.size, self.seed = agent, team, size, seed

    @property
    def name(self) -> str:
        return f"{self.agent} {self.team} {self.size}" + ("" if self.seed is None else f" seed {self.seed}")

    def directory(self, runs: Path) -> Path | None:
        """The job's run directory (``<num>_<agent>_<team>_<size>``, or in a table of
        ``--seeds`` ``<agent>_<team>_<size>_seed<seed>``: ``SEEDED_SUBDIR``), once Hydra made it."""
        if self.seed is not None:
            seeded = runs / f"{self.agent}_{self.team}_{self.size}_seed{self.seed}"
            return seeded if seeded.is_dir() else None
        found = sorted(runs.glob(f"*_{self.agent}_{self.team}_{self.size}"))
        return found[0] if found else None

    def progress(self, runs: Path) -> dict | None:
        run_dir = self.directory(runs)
        try:
            return json.loads((run_dir / PROGRESS).read_text()) if run_dir else None
        except (OSError, ValueError):  # not written yet, or being replaced
            return None

    def done_fraction(self, progress: dict | None, costs: Costs | None = None) -> float:
        """How much of the job is done, from 0 to 1: its training episodes and its
        evaluations (the one under way by its episodes ended and steps played), each part
        weighted by its seconds in ``costs`` where they are for this job's schedule, else
        training as ``TRAINING_SHARE`` of the job and the evaluations alike."""
        if progress is None:
            return 0.0
        if progress["complete"]:
            return 1.0
        under_way = progress.get("evaluating")
        # half by the episodes ended, half by the steps played
        partial = 0.0 if not under_way else 0.5 * (under_way["ended"] / under_way["episodes"]
                                                   + under_way["step"] / under_way["max_steps"])
        if costs is not None and costs.schedule == progress["schedule"] and costs.total > 0:
            done, before = 0.0, 0
            for after, training, evaluation in zip(costs.schedule, costs.training, costs.evaluation):
                done += training * min(max((progress["episode"] - before) / (after - before), 0.0), 1.0)
                before = after
                if after in progress["evaluated"]:
                    done += evaluation
                elif under_way and under_way["after_episodes"] == after:
                    done += evaluation * partial
            return done / costs.total
        scored = (len(progress["evaluated"]) + partial) / max(len(progress["schedule"]), 1)
        trained = progress["episode"] / max(progress["episodes"], 1)
        return TRAINING_SHARE * trained + (1 - TRAINING_SHARE) * scored


@dataclass
class Costs:
    """What each part of a job took the complete runs of its cell (its other seeds in the
    same ``--runs``), in seconds, averaged over them: for each checkpoint of ``schedule``,
    the training since the previous one and its evaluation."""

    schedule: list[int]
    training: list[float]
    evaluation: list[float]
    runs: int

    @property
    def total(self) -> float:
        return sum(self.training) + sum(self.evaluation)

    @classmethod
    def of_cell(cls, job: Job, runs: Path) -> Costs | None:
        """The costs of ``job``'s cell from its complete learning runs that recorded them
        all (``training_seconds`` in every evaluation), for the schedule most of them
        share; None where there are none (a table of one seed, an agent that learns
        nothing, whose checkpoints share one evaluation, or runs that predate the record)."""
        if job.seed is None:
            return None
        by_schedule: dict[tuple[int, ...], list[list[dict]]] = {}
        for path in sorted(runs.glob(f"{job.agent}_{job.team}_{job.size}_seed*/results.json")):
            try:
                results = json.loads(path.read_text())
            except (OSError, ValueError):  # being replaced
                continue
            evaluations = results["evaluations"]
            planned = schedule(results["config"]["train"]["evaluate_after"])
            recorded = all(e.get("training_seconds") is not None for e in evaluations)
            if results["seed"] != job.seed and results["learns"] and recorded and evaluated(evaluations) == planned:
                by_schedule.setdefault(tuple(planned), []).append(evaluations)
        if not by_schedule:
            return None
        planned, complete = max(by_schedule.items(), key=lambda item: len(item[1]))

        def mean(key: str) -> list[float]:
            return [sum(run[i][key] for run in complete) / len(complete) for i in range(len(planned))]

        return cls(list(planned), mean("training_seconds"), mean("seconds"), len(complete))


@dataclass
class Sweep:
    """Agents, sizes and seeds whose every combination (with every team) is one Hydra sweep."""

    agents: list[str]
    sizes: list[int]
    seeds: list[int]
    curve: bool = False  # evaluated at the --curve-checkpoints too


def seeds_for(args: argparse.Namespace, agent: str, size: int) -> list[int]:
    """The training seeds of ``agent`` at ``size``: the first of ``--seeds`` for an agent of
    ``--one-seed``, else the first ``--seeds-at`` count of them at that size, else all."""
    if agent in args.one_seed:
        return args.seeds[:1]
    return args.seeds[:args.seeds_at.get(size, len(args.seeds))]


def sweeps(args: argparse.Namespace) -> list[Sweep]:
    """The table as sweeps run one after another, in the order of ``--agents`` (the costliest
    first) and, within an agent, of ``--sizes``: an agent's sizes with the same seeds (and
    checkpoints) are one sweep, and consecutive agents with the same sizes, seeds and
    checkpoints share one. With one seed list for everything, the whole table is one sweep."""
    out: list[Sweep] = []
    for agent in args.agents:
        parts: list[Sweep] = []
        for size in args.sizes:
            seeds = seeds_for(args, agent, size)
            curve = bool(args.curve_checkpoints) and agent in args.curve_agents and size in args.curve_sizes
            if parts and (parts[-1].seeds, parts[-1].curve) == (seeds, curve):
                parts[-1].sizes.append(size)
            else:
                parts.append(Sweep([agent], [size], seeds, curve))
        if len(parts) == 1 and out and (out[-1].sizes, out[-1].seeds, out[-1].curve) == (
                parts[0].sizes, parts[0].seeds, parts[0].curve):
            out[-1].agents.append(agent)
        else:
            out += parts
    return out


def sweep_jobs(args: argparse.Namespace, sweep: Sweep) -> list[Job]:
    """The sweep's jobs in the order its sweep runs them (agents slowest, seeds fastest)."""
    return [Job(agent, team, size, seed if args.seeded else None)
            for agent, size, team, seed in itertools.product(sweep.agents, sweep.sizes, args.teams, sweep.seeds)]


def sweep_arguments(args: argparse.Namespace, sweep: Sweep) -> list[str]:
    """The sweep's command line, as ``adhoc-train -m`` takes it; agents vary slowest,
    so the costliest jobs start first. A table of ``--seeds`` names each run's seed in
    its directory; a sweep of the learning curves adds their checkpoints to the table's."""
    arguments = [
        "-m", f"agent={','.join(sweep.agents)}", f"world={','.join(map(str, sweep.sizes))}", f"team={','.join(args.teams)}",
        f"seed={','.join(map(str, sweep.seeds))}", f"hydra.sweep.dir={args.runs}",
    ]
    if args.seeded:
        arguments.append(f"hydra.sweep.subdir={SEEDED_SUBDIR}")
    if args.jobs > 1:
        arguments += ["hydra/launcher=parallel", f"hydra.launcher.n_jobs={args.jobs}"]
    if not sweep.curve:
        return arguments + list(args.overrides)
    checkpoints = sorted({*args.checkpoints, *args.curve_checkpoints})
    return arguments + [o for o in args.overrides if override_key(o) != "train.evaluate_after"] + [
        f"train.evaluate_after=[{','.join(map(str, checkpoints))}]"]


SESSIONS = "reproduce.json"


class Sessions:
    """The wall time of every session this table ran in (``<runs>/reproduce.json``),
    kept up to date while it runs, so that a session that is killed still counts. Each
    session names its command: a table grows by other commands in the same ``--runs``
    (more seeds, more agents), and its wall time is all of theirs."""

    def __init__(self, runs: Path, command: str):
        self.path = runs / SESSIONS
        self.state = json.loads(self.path.read_text()) if self.path.exists() else {"sessions": []}
        self.state["sessions"].append({"started": datetime.now(timezone.utc).isoformat(timespec="seconds"), "seconds": 0.0,
                                       "command": command})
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


class Pace:
    """A job's progress in this session: where it stood when it was first seen moving,
    and where it stands now, each with the time it was seen."""

    def __init__(self, fraction: float | None):
        self.fraction, self.seen = fraction, time.monotonic()
        self.moved: tuple[float, float] | None = None  # (time, fraction) of its first move

    def observe(self, fraction: float | None, now: float) -> None:
        if self.moved is None and fraction is not None and fraction != self.fraction:
            self.moved = (now, fraction)
        self.fraction, self.seen = fraction, now

    @property
    def running(self) -> bool:
        return self.moved is not None and self.fraction is not None and self.fraction < 1.0

    def seconds_left(self) -> float | None:
        """The rest of the job at the pace it has kept since it first moved; None until it
        has moved twice."""
        if self.moved is None or self.fraction is None or self.fraction <= self.moved[1]:
            return None
        return (1.0 - self.fraction) * (self.seen - self.moved[0]) / (self.fraction - self.moved[1])


class Monitor:
    """Status lines: jobs complete, the running ones with how far each is and how long it
    has left at its own pace (its parts weighted by its cell's ``Costs``), how many are
    still to run, and those that failed in this session.

    A job counts as running once its progress changes in this session: a job that an
    earlier session left part-way waits for its turn like one not started."""

    def __init__(self, jobs: list[Job], runs: Path):
        self.jobs, self.runs = jobs, runs
        self.began = time.monotonic()
        self.progress = {j.name: j.progress(runs) for j in jobs}
        # read once, so that a job's fractions in this session are all on one scale
        self.costs = {j.name: Costs.of_cell(j, runs) for j in jobs if self.progress[j.name] is None
                      or not self.progress[j.name]["complete"]}
        self.paces = {j.name: Pace(self.fraction(j)) for j in jobs}
        self.reported = {j.name for j in jobs if self.fraction(j) == 1.0}
        self.earlier = {j.name: (self.progress[j.name] or {}).get("failed") for j in jobs}  # marks an earlier session left
        self.told: set[str] = set()

    def fraction(self, job: Job) -> float | None:
        progress = self.progress[job.name]
        return None if progress is None else job.done_fraction(progress, self.costs.get(job.name))

    def look(self) -> None:
        """Read every job's progress once."""
        now = time.monotonic()
        for job in self.jobs:
            self.progress[job.name] = job.progress(self.runs)
            self.paces[job.name].observe(self.fraction(job), now)

    def line(self) -> str:
        self.look()
        complete = [j for j in self.jobs if self.fraction(j) == 1.0]
        elapsed = f"[{clock(time.monotonic() - self.began)}] {len(complete)}/{len(self.jobs)} jobs complete"
        if len(complete) == len(self.jobs):
            return elapsed
        failed = [j.name for j in self.jobs if self.failure(j)]
        running = []
        for job in self.jobs:
            pace = self.paces[job.name]
            if pace.running and not self.failure(job):
                left = pace.seconds_left()
                running.append(f"{job.name} ({where(self.progress[job.name])}; "
                               f"{'estimating' if left is None else f'about {clock(left)} left'})")
        waiting = len(self.jobs) - len(complete) - len(running) - len(failed)
        return (f"{elapsed}; running: {', '.join(running) or 'starting'}; {waiting} to run after them"
                + (f"; failed: {', '.join(failed)}" if failed else ""))

    def failure(self, job: Job) -> str | None:
        """The error the job stopped with in this session, as its ``progress.json`` last read
        says (``mark_failed``); an earlier session's failure is a job still to run."""
        mark = (self.progress[job.name] or {}).get("failed")
        return mark["error"] if mark and mark != self.earlier[job.name] else None

    def finished_since(self) -> list[str]:
        """A line per job completed since the last call, with its scores, and one per job
        that failed since (the sweep goes on with the others)."""
        self.look()
        lines = []
        for job in self.jobs:
            failure = self.failure(job)
            if failure and job.name not in self.told:
                self.told.add(job.name)
                lines.append(f"failed: {job.name}: {failure}")
            if job.name in self.reported or self.fraction(job) != 1.0:
                continue
            self.reported.add(job.name)
            results = json.loads((job.directory(self.runs) / "results.json").read_text())
            scores = " / ".join(f"{e['mean']:.1f}" for e in results["evaluations"])
            lines.append(f"done: {job.name}: {scores} steps to capture")
        return lines


def machine() -> dict:
    """What ran the table: ``machine.machine_record`` with the cores, memory and system."""
    try:
        kib = int(next(line.split()[1] for line in Path("/proc/meminfo").read_text().splitlines()
                       if line.startswith("MemTotal")))
        memory = f"{kib / 2**20:.0f} GiB"
    except (OSError, StopIteration):
        memory = None
    return {**machine_record(), "cores": available_cores(), "memory": memory, "os": platform.platform(),
            "python": platform.python_version()}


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
        **({} if args.seeded else {"seed": args.seeds[0]}),
        "seeds": args.seeds,
        "seeds_at": {str(size): count for size, count in args.seeds_at.items()},
        "one_seed": args.one_seed,
        "curve_checkpoints": args.curve_checkpoints,
        **({"curve_agents": args.curve_agents, "curve_sizes": args.curve_sizes} if args.curve_checkpoints else {}),
        "runs": [{"agent": j.agent, "team": j.team, "world": j.size, "seed": args.seeds[0] if j.seed is None else j.seed,
                  "directory": j.directory(args.runs).name} for j in jobs],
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


class Refused(Exception):
    """A bad option or override; the message is one line. Not a ValueError, which argparse
    would catch in a type and restate as "invalid value" after the option's name."""


class OneLineParser(argparse.ArgumentParser):
    """argparse whose refusals are a ``Refused`` (one line) rather than the usage and an exit."""

    def error(self, message: str):
        raise Refused(f"{message} ({PROG} --help lists the options)")


def checked(option: str, convert: Callable[[str], float], allowed: str, ok: Callable[[float], bool]):
    """An argparse type: ``convert`` of the value where ``ok`` holds, else refused as
    ``--option=value`` with what is ``allowed``."""
    def parse(value: str) -> float:
        try:
            number = convert(value)
        except ValueError:
            number = None
        if number is None or not ok(number):
            raise Refused(f"{option}={value} is invalid: must be {allowed}")
        return number
    return parse


def check_choices(option: str, values: list[str], group: str) -> None:
    """Each of ``values`` names a config of ``group`` (``conf/<group>/``)."""
    options = group_options(group)
    for value in values:
        if value not in options:
            raise Refused(f"{option} {value} is not available: choose one of {', '.join(options)}")


def seeds_option(args: argparse.Namespace) -> tuple[list[int], dict[int, int]]:
    """The training seeds (``--seeds``, or ``--seed`` as one) and, from ``--seeds-at``, the
    count of them each size runs with."""
    if args.seed is not None and args.seeds is not None:
        raise Refused("--seed and --seeds both given: give one (--seeds for several seeds)")
    seeds = args.seeds or [0 if args.seed is None else args.seed]
    twice = next((seed for i, seed in enumerate(seeds) if seed in seeds[:i]), None)
    if twice is not None:
        raise Refused(f"--seeds {twice} is given twice: each seed once")
    counts = {}
    for value in args.seeds_at:
        size, _, count = value.partition("=")
        if not (size.isdigit() and int(size) in args.sizes and count.isdigit() and 1 <= int(count) <= len(seeds)):
            raise Refused(f"--seeds-at {value} is invalid: must be SIZE=COUNT with SIZE one of the --sizes "
                          f"({', '.join(map(str, args.sizes))}) and COUNT from 1 to {len(seeds)} (the seeds given)")
        counts[int(size)] = int(count)
    return seeds, counts


def options_then_overrides(argv: list[str]) -> list[str]:
    """``argv`` with its overrides after ``--``, so that an option taking several values
    (``--seeds 0 1 eval.episodes=10``) ends where the overrides begin."""
    if "--" in argv:
        return list(argv)
    values_of = {"--runs", "--out"}  # a directory's name may hold "="
    overrides = [i for i, arg in enumerate(argv) if OVERRIDE.match(arg) and (i == 0 or argv[i - 1] not in values_of)]
    return [arg for i, arg in enumerate(argv) if i not in overrides] + ["--"] + [argv[i] for i in overrides]


def curve_option(args: argparse.Namespace) -> None:
    """Check the learning curves' options and fill in their defaults, with the table's own
    checkpoints (``train.evaluate_after`` as the overrides leave it) in ``args.checkpoints``."""
    args.curve_agents = [a for a in args.agents if a not in args.one_seed] if args.curve_agents is None else args.curve_agents
    check_choices("--curve-agents", args.curve_agents, "agent")
    args.curve_sizes = args.sizes if args.curve_sizes is None else args.curve_sizes
    check_choices("--curve-sizes", [str(size) for size in args.curve_sizes], "world")
    args.curve_sizes = [int(size) for size in args.curve_sizes]
    given = [o for o in args.overrides if "=" in o and override_key(o) == "train.evaluate_after"]
    try:
        args.checkpoints = sorted(compose_config(*given).train.evaluate_after)
    except ConfigError as error:
        raise Refused(str(error)) from None
    late = [c for c in args.curve_checkpoints if c >= args.checkpoints[-1]]
    if late:
        raise Refused(f"--curve-checkpoints {late[0]} is invalid: must be below the table's last checkpoint "
                      f"({args.checkpoints[-1]}, train.evaluate_after={args.checkpoints})")


def parse(argv: list[str] | None) -> argparse.Namespace:
    """The options and overrides, each checked, the overrides for every job of the sweep
    as ``adhoc-train`` checks them; a bad one raises ``Refused``."""
    parser = OneLineParser(prog=PROG, description=" ".join(__doc__.split("\n\n")[0].split()))
    parser.add_argument("--jobs", type=checked("--jobs", int, "an integer >= 1", lambda n: n >= 1),
                        default=available_cores(), help="jobs side by side (default: the cores)")
    parser.add_argument("--runs", type=Path, default=Path("outputs/thesis-table"), help="the sweep directory")
    parser.add_argument("--out", type=Path, default=Path("results/thesis-table"), help="where the report goes")
    parser.add_argument("--seed", type=checked("--seed", int, "an integer >= 0", lambda n: n >= 0), default=None,
                        help="the training seed of every job (default 0); --seeds for several")
    parser.add_argument("--seeds", nargs="+", type=checked("--seeds", int, "integers >= 0", lambda n: n >= 0),
                        help="training seeds: every job runs with each, its directory naming the seed (one seed too)")
    parser.add_argument("--seeds-at", nargs="+", default=[], metavar="SIZE=COUNT",
                        help="at world SIZE, only the first COUNT of --seeds")
    parser.add_argument("--one-seed", nargs="+", default=[], metavar="AGENT",
                        help="agents that run with the first of --seeds only (those that learn nothing)")
    parser.add_argument("--curve-checkpoints", nargs="+", default=[], metavar="EPISODES",
                        type=checked("--curve-checkpoints", int, "integers >= 1", lambda n: n >= 1),
                        help="more checkpoints (training episodes) for the learning curves")
    parser.add_argument("--curve-agents", nargs="+", metavar="AGENT",
                        help="the agents evaluated at them (default: those not in --one-seed)")
    parser.add_argument("--curve-sizes", nargs="+", metavar="SIZE", help="the world sizes (default: every one)")
    parser.add_argument("--agents", nargs="+", default=list(AGENTS))
    parser.add_argument("--teams", nargs="+", default=list(TEAMS))
    parser.add_argument("--sizes", nargs="+", default=list(map(str, SIZES)))
    parser.add_argument("--every", type=checked("--every", float, "a number > 0", lambda x: x > 0), default=60.0,
                        help="seconds between status lines")
    parser.add_argument("overrides", nargs="*", help="key=value settings for every job")
    args = parser.parse_args(options_then_overrides(sys.argv[1:] if argv is None else argv))
    check_choices("--agents", args.agents, "agent")
    check_choices("--teams", args.teams, "team")
    check_choices("--sizes", args.sizes, "world")
    args.sizes = [int(size) for size in args.sizes]  # the world configs are named by their size
    check_choices("--one-seed", args.one_seed, "agent")
    args.seeded = args.seeds is not None  # --seeds, even of one seed, names each run's seed in its directory
    args.seeds, args.seeds_at = seeds_option(args)
    curve_option(args)
    bad = [o for o in args.overrides if "=" not in o or o.startswith(("agent=", "team=", "world=", "seed=", "hydra."))]
    if bad:
        raise Refused(f"override {bad[0]!r} is invalid: give key=value settings; the agents, teams, sizes and seed "
                      "have their own options, and the directories are --runs and --out")
    try:
        for sweep in sweeps(args):
            preflight(sweep_arguments(args, sweep))
    except (ConfigError, CheckpointError) as error:
        raise Refused(str(error)) from None
    return args


def main(argv: list[str] | None = None) -> int:
    try:
        args = parse(argv)
    except Refused as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    command = shlex.join([*PROG.split(), *(sys.argv[1:] if argv is None else argv)])
    plan = sweeps(args)
    jobs = [job for sweep in plan for job in sweep_jobs(args, sweep)]
    args.runs.mkdir(parents=True, exist_ok=True)  # only once every job's config has passed
    sessions = Sessions(args.runs, command)
    monitor = Monitor(jobs, args.runs)
    one_after_another = f" in {len(plan)} sweeps one after another" if len(plan) > 1 else ""
    print(f"{len(jobs)} jobs, {args.jobs} side by side{one_after_another}, in {args.runs} "
          f"(log: {args.runs / 'sweep.log'}); {len(monitor.reported)} already complete", flush=True)
    process = None
    try:
        with sigterm_as_interrupt():
            for sweep in plan:
                if all(job.name in monitor.reported for job in sweep_jobs(args, sweep)):
                    continue  # every job of it is complete
                with open(args.runs / "sweep.log", "ab") as log:
                    process = subprocess.Popen([sys.executable, "-m", "adhoc_torchrl.cli", *sweep_arguments(args, sweep)],
                                               stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
                keep_priority(process.pid)
                watch(process, monitor, sessions, args.every)
                if process.returncode != 0:
                    break
    except KeyboardInterrupt as interrupt:
        if process is not None:
            os.killpg(process.pid, signal.SIGTERM)  # every job stops as on a cluster's pre-emption; checkpoints are kept
            try:
                process.wait(timeout=120)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)
        sessions.tick()
        print(f"interrupted: run the same command again to continue ({monitor.line()})", file=sys.stderr)
        return 143 if isinstance(interrupt, Terminated) else 130
    sessions.tick()
    for line in monitor.finished_since():
        print(line, flush=True)
    incomplete = [j.name for j in jobs if j.done_fraction(j.progress(args.runs)) < 1.0]
    status = 0 if process is None else process.returncode
    if status != 0 or incomplete:
        tail = (args.runs / "sweep.log").read_text(errors="replace").strip().splitlines()[-5:]
        print(f"error: the sweep stopped (exit {status}) with {len(incomplete)} jobs incomplete; "
              f"the end of {args.runs / 'sweep.log'}:\n  " + "\n  ".join(tail), file=sys.stderr)
        return status or 1
    publish(args, jobs, sessions, command)
    return 0


def keep_priority(pid: int) -> None:
    """Give the sweep's scheduling group this process's nice value. The sweep runs in a session
    of its own (one signal stops all its jobs), and where Linux schedules by autogroup a new
    session is a new group at nice 0 that shares the CPU equally with the others whatever its
    processes' nice: ``nice adhoc-reproduce`` would not make the table yield to other work."""
    try:
        Path(f"/proc/{pid}/autogroup").write_text(str(os.nice(0)))
    except OSError:  # no autogroup (another OS, or a kernel without it)
        pass


def watch(process: subprocess.Popen, monitor: Monitor, sessions: Sessions, every: float) -> None:
    """Until the sweep ends: each job's scores as it completes, a status line every ``every`` seconds."""
    next_line = time.monotonic() + every
    next_look = 0.0  # every job's progress.json is read at most every FINISHED_SECONDS
    while process.poll() is None:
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
