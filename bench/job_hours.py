"""How long each job of a sweep took, from its run directories: the figures to plan a table by.

A run whose every checkpoint recorded its training (``training_seconds`` in
``results.json``) has exact job hours: its training and evaluations summed, each across
resumes. An older run's are read from its ``train.log``: each start of the run (a ``run
directory:`` line) opens a part that lasts to the part's last line, and the parts are
summed, so a run resumed over several sessions counts only the time it ran. The part of a
session after a run's last line (an interrupted evaluation writes none) is not counted, so
such a run interrupted part-way reads low: its job hours are a lower bound. The
evaluations' hours are exact for every run: each evaluation's ``seconds`` sum its own parts
across resumes (an agent that learns nothing plays one evaluation for all its checkpoints,
counted once). All are wall time: jobs that shared the cores with others read as long as
they took, not as they would alone.

Prints one row per agent, team and world (runs, the median and range of job hours, the
median hours of the evaluations) and the totals; with ``--sessions`` the wall time of the
``reproduce*.json`` files given (each a command's sessions, as ``adhoc-reproduce`` keeps them):
each command's, their sum, and the time any of them ran (commands side by side count once).

    PYTHONPATH=. python bench/job_hours.py results/thesis-table-seeds/runs --sessions results/thesis-table-seeds/reproduce-*.json
"""
from __future__ import annotations

import argparse
import json
import re
import statistics
from collections import defaultdict
from datetime import datetime, timedelta
from pathlib import Path

LINE = re.compile(r"\[(\d{4}-\d\d-\d\d \d\d:\d\d:\d\d),\d+\] (.*)")
START = "run directory: "


def job_seconds(log: Path) -> float:
    """The seconds a run ran by its log: from each ``run directory:`` line to the last line before the next start."""
    total, began, last = 0.0, None, None
    for line in log.read_text().splitlines():
        found = LINE.match(line)
        if not found:
            continue
        when, message = datetime.strptime(found.group(1), "%Y-%m-%d %H:%M:%S"), found.group(2)
        if message.startswith(START) or message.endswith("is complete: nothing to do"):
            if began is not None:
                total += (last - began).total_seconds()
            began = when if message.startswith(START) else None
        last = when
    if began is not None:
        total += (last - began).total_seconds()
    return total


def evaluation_seconds(results: dict) -> float:
    """The seconds a run spent evaluating; an agent that learns nothing, with no team
    schedule, evaluated once and copied that evaluation to its other checkpoints."""
    evaluations = results["evaluations"]
    if not results["learns"] and not results["config"]["train"].get("team_schedule"):
        evaluations = evaluations[:1]
    return sum(e.get("seconds", 0.0) for e in evaluations)


def recorded_seconds(results: dict) -> float | None:
    """The run's exact seconds, training and evaluations, where every checkpoint recorded its training."""
    trained = [e.get("training_seconds") for e in results["evaluations"]]
    return None if None in trained else sum(trained) + evaluation_seconds(results)


def elapsed_seconds(sessions: list[dict]) -> float:
    """The time any of ``sessions`` (``started``, ``seconds``) ran: their intervals' union."""
    spans = sorted((start, start + timedelta(seconds=s["seconds"]))
                   for s in sessions for start in [datetime.fromisoformat(s["started"])])
    total, (begin, end) = 0.0, spans[0]
    for start, stop in spans[1:]:
        if start > end:
            total += (end - begin).total_seconds()
            begin = start
        end = max(end, stop)
    return total + (end - begin).total_seconds()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", type=Path, help="a directory of run directories (a sweep, or a published runs/)")
    parser.add_argument("--sessions", type=Path, nargs="*", default=[], help="reproduce.json files: their wall time")
    args = parser.parse_args()
    cells: dict[tuple, list[tuple[float, float]]] = defaultdict(list)
    exact = 0
    for results_path in sorted(args.runs.glob("*/results.json")):
        results = json.loads(results_path.read_text())
        log = results_path.with_name("train.log")
        recorded = recorded_seconds(results)
        if recorded is None and not log.exists():
            continue
        exact += recorded is not None
        seconds = recorded if recorded is not None else job_seconds(log)
        cells[(results["agent"], results["team"], results["world"])].append((seconds, evaluation_seconds(results)))
    print(f"{'agent':16s} {'team':7s} {'N':>3s} {'runs':>4s} {'job h':>6s} {'range':>11s} {'evaluations h':>13s}")
    total = evaluated = 0.0
    for (agent, team, world), jobs in sorted(cells.items(), key=lambda c: (c[0][2], c[0][0], c[0][1])):
        hours = [max(seconds, evaluations) / 3600 for seconds, evaluations in jobs]
        total += 3600 * sum(hours)
        evaluated += sum(e for _, e in jobs)
        print(f"{agent:16s} {team:7s} {world:3d} {len(jobs):4d} {statistics.median(hours):6.2f} "
              f"{min(hours):5.2f}-{max(hours):<5.2f} {statistics.median(e / 3600 for _, e in jobs):13.2f}")
    print(f"all {sum(len(j) for j in cells.values())} runs: at least {total / 3600:.1f} job hours "
          f"({exact} runs exact, the others from their logs), {evaluated / 3600:.1f} of them evaluating")
    if args.sessions:
        sessions = [json.loads(p.read_text())["sessions"] for p in args.sessions]
        wall = [sum(s["seconds"] for s in command) for command in sessions]
        print(f"wall time of {len(wall)} command(s): {sum(wall) / 3600:.1f} h "
              f"({', '.join(f'{p.name} {w / 3600:.1f}' for p, w in zip(args.sessions, wall))})")
        print(f"elapsed: {elapsed_seconds([s for command in sessions for s in command]) / 3600:.1f} h "
              f"(the time any of the commands ran)")


if __name__ == "__main__":
    main()
