"""Turn a multirun directory into the thesis's table and bar charts.

    python -m adhoc_torchrl.experiment.report outputs/multirun/2026-12-13/10-00-00 [--out DIR]

Reads every ``results.json`` below the directory and writes ``report.md`` and
``report.csv`` (agent x team x world x checkpoint: mean steps to capture, 90%
interval, capped count) and one bar chart per team and world size
(``chart_<team>_<world>.png``: steps to capture after each checkpoint, one bar
per agent, interval whiskers).
"""
from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

AGENT_ORDER = ["mcts", "plastic", "plastic_nn", "dqn", "handcoded", "random"]
COLUMNS = ["agent", "team", "world", "after_episodes", "mean", "low", "high", "capped", "episodes"]


class ReportError(ValueError):
    """A directory that holds no usable results; the message is one line."""


def collect(root: Path) -> list[dict]:
    """One row per (run, checkpoint), sorted for reading."""
    rows = []
    for path in sorted(root.rglob("results.json")):
        try:
            results = json.loads(path.read_text())
            for evaluation in results["evaluations"]:
                rows.append({
                    "agent": results["agent"], "team": results["team"], "world": int(results["world"]),
                    **{k: evaluation[k] for k in COLUMNS[3:]},
                })
        except (json.JSONDecodeError, KeyError, TypeError) as error:
            raise ReportError(f"{path} is not a results file of this project ({error})") from None
    if not rows:
        raise ReportError(f"no results.json under {root}")
    rank = {name: i for i, name in enumerate(AGENT_ORDER)}
    rows.sort(key=lambda r: (r["team"], r["world"], rank.get(r["agent"], len(rank)), r["agent"], r["after_episodes"]))
    return rows


def write_csv(rows: list[dict], path: Path) -> None:
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)


def markdown(rows: list[dict]) -> str:
    checkpoints = sorted({r["after_episodes"] for r in rows})
    lines = [
        "Mean steps to capture (lower is better), 90% t-interval, capped episodes in parentheses.",
        "",
        "| team | world | agent | " + " | ".join(f"after {c}" for c in checkpoints) + " |",
        "| --- | ---: | --- | " + " | ".join("---:" for _ in checkpoints) + " |",
    ]
    groups: dict[tuple, dict] = {}
    for r in rows:
        groups.setdefault((r["team"], r["world"], r["agent"]), {})[r["after_episodes"]] = r
    for (team, world, agent), by_checkpoint in groups.items():
        cells = []
        for c in checkpoints:
            r = by_checkpoint.get(c)
            cells.append("" if r is None else f"{r['mean']:.1f} [{r['low']:.1f}, {r['high']:.1f}] ({r['capped']})")
        lines.append(f"| {team} | {world} | {agent} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def charts(rows: list[dict], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    for team, world in sorted({(r["team"], r["world"]) for r in rows}):
        group = [r for r in rows if r["team"] == team and r["world"] == world]
        agents = list(dict.fromkeys(r["agent"] for r in group))
        checkpoints = sorted({r["after_episodes"] for r in group})
        width = 0.8 / len(agents)
        fig, ax = plt.subplots(figsize=(max(5.0, 1.6 + 1.6 * len(checkpoints)), 3.6))
        for i, agent in enumerate(agents):
            by_checkpoint = {r["after_episodes"]: r for r in group if r["agent"] == agent}
            xs = [j + (i - (len(agents) - 1) / 2) * width for j, c in enumerate(checkpoints) if c in by_checkpoint]
            picked = [by_checkpoint[c] for c in checkpoints if c in by_checkpoint]
            means = [r["mean"] for r in picked]
            errors = [[r["mean"] - r["low"] for r in picked], [r["high"] - r["mean"] for r in picked]]
            ax.bar(xs, means, width, yerr=errors, capsize=3, label=agent)
        ax.set_xticks(range(len(checkpoints)), [str(c) for c in checkpoints])
        ax.set_xlabel("training episodes")
        ax.set_ylabel("steps to capture")
        ax.set_title(f"{team} teammates, {world}x{world} world")
        ax.legend(fontsize="small")
        fig.tight_layout()
        path = out / f"chart_{team}_{world}.png"
        fig.savefig(path, dpi=120)
        plt.close(fig)
        written.append(path)
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m adhoc_torchrl.experiment.report", description=__doc__.splitlines()[0])
    parser.add_argument("multirun", type=Path, help="a multirun (or any) directory holding results.json files")
    parser.add_argument("--out", type=Path, default=None, help="where to write (default: the multirun directory)")
    args = parser.parse_args(argv)
    try:
        if not args.multirun.is_dir():
            raise ReportError(f"{args.multirun} is not a directory")
        rows = collect(args.multirun)
    except ReportError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    out = args.out or args.multirun
    out.mkdir(parents=True, exist_ok=True)
    write_csv(rows, out / "report.csv")
    table = markdown(rows)
    (out / "report.md").write_text(table)
    written = charts(rows, out)
    print(table)
    print(f"wrote {out / 'report.md'}, {out / 'report.csv'} and {len(written)} charts")
    return 0


if __name__ == "__main__":
    sys.exit(main())
