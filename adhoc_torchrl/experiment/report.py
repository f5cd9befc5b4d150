"""Turn a multirun directory into the thesis's table and bar charts.

    python -m adhoc_torchrl.experiment.report outputs/multirun/2026-12-13/10-00-00 [--out DIR]

Reads every ``results.json`` below the directory. Runs are grouped by their whole
config except ``seed`` (``results.json`` carries it; older runs are read from
``.hydra/config.yaml``; a setting a run's config lacks, because the run predates it,
counts as its default): the runs of one group are seeds of one experiment, and
are aggregated (mean over seeds of each seed's mean, the standard deviation
across seeds, the seed count). Where one (agent, team, world) holds groups whose
configs differ in anything else, each is a row of its own, named by the keys
that differ. A results file that cannot be read is skipped with a one-line
warning naming it.

Writes ``report.md`` (one row per group and checkpoint; where runs measured their
models against the truth, a second table of those measures), ``report.csv`` (one
row per seed and checkpoint, with the ``seed`` and the differing settings) and
one bar chart per team and world size (``chart_<team>_<world>.png``: one bar per
group, every agent in the same colour on every chart, 90% whiskers and n).
Where a cell has several seeds, ``statistics.seed_section`` adds rliable's
estimates across seeds to both files, with their figures (``--pairs``,
``--bootstrap-seed`` and ``--reps`` set them).
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path

from adhoc_torchrl.experiment import figures, statistics
from adhoc_torchrl.experiment.checkpoint import flat_config
from adhoc_torchrl.experiment.config import schema
from adhoc_torchrl.settings import declared, default_of

AGENT_ORDER = ["mcts", "mcts_plus", "mcts_true_team", "mcts_library", "plastic", "plastic_nn", "dqn", "handcoded", "random"]
COLOURS = {"mcts": "#1f77b4", "mcts_plus": "#aec7e8", "mcts_true_team": "#17becf", "mcts_library": "#9467bd",
           "plastic": "#ff7f0e", "plastic_nn": "#2ca02c", "dqn": "#d62728", "handcoded": "#7f7f7f", "random": "#8c564b"}
HATCHES = ["", "//", "..", "xx"]
# kind: "seed" (a run's own t-interval), "mean" or "iqm" (across seeds, bootstrap CI), "t" (the mean across seeds,
# its t-interval)
COLUMNS = ["agent", "team", "world", "variant", "seed", "after_episodes", "mean", "low", "high", "capped", "episodes",
           "confidence", "kind"]
NOT_THE_EXPERIMENT = ("seed", "threads", "logger.", "eval.truth_")  # what may differ between the seeds of one experiment


class ReportError(ValueError):
    """A directory that holds no usable results; the message is one line."""


def _config(path: Path, results: dict) -> dict:
    """The run's resolved config, flat, without what does not define the experiment."""
    config = results.get("config")
    if config is None:
        saved = path.parent / ".hydra" / "config.yaml"
        if saved.exists():
            from omegaconf import OmegaConf

            config = OmegaConf.to_container(OmegaConf.load(saved), resolve=False)
    flat = flat_config(config or {})
    return {k: v for k, v in flat.items() if not k.startswith(NOT_THE_EXPERIMENT) and not k.startswith("hydra.")}


def _read(path: Path) -> list[dict]:
    """One row per checkpoint of the run at ``path``; ValueError (one line) if it is not a results file."""
    try:
        results = json.loads(path.read_bytes().decode("utf-8"))
        config = _config(path, results)
        rows = []
        for evaluation in results["evaluations"]:
            row = {"agent": str(results["agent"]), "team": str(results["team"]), "world": int(results["world"]),
                   "seed": int(results.get("seed", 0)), "after_episodes": int(evaluation["after_episodes"]),
                   "config": config, "kind": "seed", "learns": bool(results.get("learns", True)),
                   "steps": [int(s) for s in evaluation.get("steps", [])]}
            for key in ("mean", "low", "high"):
                row[key] = float(evaluation[key])
            row["capped"], row["episodes"] = int(evaluation["capped"]), int(evaluation["episodes"])
            row["confidence"] = float(evaluation.get("confidence", 0.9))
            row["truth"] = {key: float(value) for key, value in evaluation.get("truth", {}).items()}
            if not all(math.isfinite(row[k]) for k in ("mean", "low", "high")):
                raise ValueError("a score is not a finite number")
            rows.append(row)
        return rows
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ValueError(f"not readable as JSON ({type(error).__name__})") from None
    except (KeyError, TypeError, ValueError, AttributeError) as error:
        raise ValueError(f"not a results file of this project ({type(error).__name__}: {error})") from None


def setting_defaults(agent: str, team: str) -> dict:
    """Every setting's default for ``agent`` with ``team``, by its key: a new setting's
    default keeps what runs did before it, so a run that lacks the key ran with it."""
    sections = {"agent": f"agent={agent}", "team": f"team={team}"}
    defaults = {}
    for section, prefix, cls in schema():
        if sections.get(prefix.rstrip("."), section) != section:
            continue  # another agent's or team's settings
        for f in declared(cls):
            defaults[prefix + f.name] = default_of(f)
    return defaults


def collect(root: Path) -> list[dict]:
    """One row per (run, checkpoint), each with its ``variant`` (the settings that set its
    group apart within its agent, team and world; "" where there is one group), sorted."""
    rows = []
    for path in sorted(root.rglob("results.json")):
        try:
            rows.extend(_read(path))
        except ValueError as error:
            print(f"warning: skipped {path}: {error}", file=sys.stderr)
    if not rows:
        raise ReportError(f"no results.json under {root}")
    cells: dict[tuple, list[dict]] = {}
    for row in rows:
        cells.setdefault((row["agent"], row["team"], row["world"]), []).append(row)
    for (agent, team, _), cell_rows in cells.items():
        keys = sorted({k for row in cell_rows for k in row["config"]})
        defaults = setting_defaults(agent, team)
        for row in cell_rows:  # a run from before a setting existed ran with its default
            row["config"] = {k: row["config"].get(k, defaults.get(k)) for k in keys}
        configs = [row["config"] for row in cell_rows]
        differ = [k for k in keys if len({json.dumps(c[k], sort_keys=True) for c in configs}) > 1]
        for row in cell_rows:
            row["variant"] = " ".join(f"{k}={row['config'][k]}" for k in differ)
    rank = {name: i for i, name in enumerate(AGENT_ORDER)}
    rows.sort(key=lambda r: (r["team"], r["world"], rank.get(r["agent"], len(rank)), r["agent"], r["variant"],
                             r["after_episodes"], r["seed"]))
    return rows


def aggregate(rows: list[dict]) -> list[dict]:
    """One row per (agent, team, world, variant, checkpoint) over its seeds: ``mean`` the
    mean of the seeds' means, ``spread`` their standard deviation (0 for one seed),
    ``seeds`` the count; one seed keeps its own interval."""
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault((r["agent"], r["team"], r["world"], r["variant"], r["after_episodes"]), []).append(r)
    out = []
    for (agent, team, world, variant, after), group in groups.items():
        means = [r["mean"] for r in group]
        mean = sum(means) / len(means)
        spread = math.sqrt(sum((m - mean) ** 2 for m in means) / (len(means) - 1)) if len(means) > 1 else 0.0
        out.append({"agent": agent, "team": team, "world": world, "variant": variant, "after_episodes": after,
                    "mean": mean, "spread": spread, "seeds": len(group), "low": group[0]["low"],
                    "high": group[0]["high"], "capped": sum(r["capped"] for r in group),
                    "episodes": sum(r["episodes"] for r in group), "confidence": group[0]["confidence"]})
    return out


def write_csv(rows: list[dict], path: Path) -> None:
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction="ignore", lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)


def _cell(r: dict) -> str:
    if r["seeds"] > 1:
        return f"{r['mean']:.1f} ± {r['spread']:.1f} (n = {r['seeds']} seeds, {r['capped']} capped)"
    if r["episodes"] < 2:
        return f"{r['mean']:.1f} (one episode: no interval; {r['capped']} capped)"
    return f"{r['mean']:.1f} [{r['low']:.1f}, {r['high']:.1f}] ({r['capped']})"


def markdown(summary: list[dict]) -> str:
    checkpoints = sorted({r["after_episodes"] for r in summary})
    level = f"{summary[0]['confidence']:.0%}"
    lines = [
        f"Mean steps to capture (lower is better). One seed: {level} t-interval over its episodes, capped "
        "episodes in parentheses. Several seeds: the mean over seeds ± the standard deviation across seeds.",
        "",
        "| team | world | agent | variant | " + " | ".join(f"after {c}" for c in checkpoints) + " |",
        "| --- | ---: | --- | --- | " + " | ".join("---:" for _ in checkpoints) + " |",
    ]
    rows: dict[tuple, dict] = {}
    for r in summary:
        rows.setdefault((r["team"], r["world"], r["agent"], r["variant"]), {})[r["after_episodes"]] = r
    for (team, world, agent, variant), by_checkpoint in rows.items():
        cells = ["" if c not in by_checkpoint else _cell(by_checkpoint[c]) for c in checkpoints]
        lines.append(f"| {team} | {world} | {agent} | {variant or '-'} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


TRUTH_COLUMNS = {"teammate_cross_entropy": "teammate CE", "teammate_kl": "teammate KL", "teammate_top_hit": "top hit",
                 "world_kl": "world KL", "world_tv": "world TV", "capture_error": "capture error",
                 "capture_error_on_captures": "on captures"}


def truth_markdown(rows: list[dict]) -> str:
    """The second table, the learned models against the truth (docs/learning.md, "Models
    against the truth"): one row per agent, team, world, variant and checkpoint, each
    measure the mean over the seeds that hold it; "" where no run holds any."""
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        if r.get("truth"):
            groups.setdefault((r["agent"], r["team"], r["world"], r["variant"], r["after_episodes"]), []).append(r["truth"])
    if not groups:
        return ""
    lines = [
        "## Models against the truth",
        "",
        "The learned models the planner samples from, measured on states of each evaluation's play: cross-entropy "
        "and KL (nats) against the true team, the share of top choices the true team can take, KL (floored) and "
        "total variation against the true transition, the capture head's error rate on the true next states and "
        "on their captures. Means over seeds; - where the agent has no such model.",
        "",
        "| agent | team | world | variant | after | seeds | " + " | ".join(TRUTH_COLUMNS.values()) + " |",
        "| --- | --- | ---: | --- | ---: | ---: | " + " | ".join("---:" for _ in TRUTH_COLUMNS) + " |",
    ]
    for (agent, team, world, variant, after), measured in groups.items():
        cells = []
        for name in TRUTH_COLUMNS:
            values = [m[name] for m in measured if name in m]
            cells.append(f"{sum(values) / len(values):.3f}" if values else "-")
        lines.append(f"| {agent} | {team} | {world} | {variant or '-'} | {after} | {len(measured)} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def charts(summary: list[dict], out: Path) -> list[Path]:
    plt = figures.pyplot()
    written = []
    for team, world in sorted({(r["team"], r["world"]) for r in summary}):
        group = [r for r in summary if r["team"] == team and r["world"] == world]
        bars = list(dict.fromkeys((r["agent"], r["variant"]) for r in group))
        checkpoints = sorted({r["after_episodes"] for r in group})
        width = 0.8 / len(bars)
        fig, ax = plt.subplots(figsize=(max(5.0, 1.6 + 1.6 * len(checkpoints)), 3.6))
        for i, (agent, variant) in enumerate(bars):
            by_checkpoint = {r["after_episodes"]: r for r in group if (r["agent"], r["variant"]) == (agent, variant)}
            picked = [by_checkpoint[c] for c in checkpoints if c in by_checkpoint]
            xs = [j + (i - (len(bars) - 1) / 2) * width for j, c in enumerate(checkpoints) if c in by_checkpoint]
            low = [r["mean"] - (r["low"] if r["seeds"] == 1 else r["mean"] - r["spread"]) for r in picked]
            high = [(r["high"] if r["seeds"] == 1 else r["mean"] + r["spread"]) - r["mean"] for r in picked]
            n = picked[0]["seeds"]
            label = f"{agent}{' ' + variant if variant else ''} (n = {n} seed{'s' if n > 1 else ''})"
            variants_before = sum(1 for other, _ in bars[:i] if other == agent)  # the agent's colour, a hatch per variant
            ax.bar(xs, [r["mean"] for r in picked], width, yerr=[low, high], capsize=3, label=label,
                   color=COLOURS.get(agent), hatch=HATCHES[variants_before % len(HATCHES)], edgecolor="white")
        ax.set_xticks(range(len(checkpoints)), [str(c) for c in checkpoints])
        ax.set_xlabel("training episodes")
        ax.set_ylabel("steps to capture")
        level = f"{group[0]['confidence']:.0%}"
        title = f"{team} teammates, {world}x{world} world\nwhiskers: {level} interval (one seed) or ±1 sd over seeds"
        written.append(figures.save_chart(fig, ax, title, out / f"chart_{team}_{world}.png"))
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="adhoc-report", description=__doc__.splitlines()[0])
    parser.add_argument("multirun", type=Path, help="a multirun (or any) directory holding results.json files")
    parser.add_argument("--out", type=Path, default=None, help="where to write (default: the multirun directory)")
    parser.add_argument("--pairs", nargs="+", default=[], metavar="X:Y",
                        help="agent pairs for the probability of improvement, beyond mcts against handcoded, dqn, plastic_nn")
    parser.add_argument("--bootstrap-seed", type=int, default=0, help="the seed of every bootstrap (default 0)")
    parser.add_argument("--reps", type=int, default=statistics.REPS, help=f"bootstrap resamples (default {statistics.REPS})")
    args = parser.parse_args(argv)
    try:
        if not args.multirun.is_dir():
            raise ReportError(f"{args.multirun} is not a directory")
        pairs = [tuple(pair.split(":")) for pair in args.pairs]
        bad = next((p for p, split in zip(args.pairs, pairs) if len(split) != 2 or not all(split)), None)
        if bad is not None:
            raise ReportError(f"--pairs {bad} is invalid: must be X:Y, two agent names")
        if args.reps < 1:
            raise ReportError(f"--reps {args.reps} is invalid: must be an integer >= 1")
        if args.bootstrap_seed < 0:
            raise ReportError(f"--bootstrap-seed {args.bootstrap_seed} is invalid: must be an integer >= 0")
        rows = collect(args.multirun)
    except ReportError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    out = args.out or args.multirun
    out.mkdir(parents=True, exist_ok=True)
    summary = aggregate(rows)
    across_seeds, aggregate_rows = statistics.seed_section(rows, out, COLOURS, pairs, args.bootstrap_seed, args.reps,
                                                           AGENT_ORDER)
    write_csv(rows + aggregate_rows, out / "report.csv")
    table = "\n".join(part for part in (markdown(summary) + across_seeds, truth_markdown(rows)) if part)
    (out / "report.md").write_text(table)
    written = charts(summary, out)
    print(table)
    statistics_figures = "; report.md names the figures of the statistics over seeds" if across_seeds else ""
    print(f"wrote {out / 'report.md'}, {out / 'report.csv'} and {len(written)} charts{statistics_figures}")
    return 0


def cli() -> None:
    """The ``adhoc-report`` command."""
    sys.exit(main())


if __name__ == "__main__":
    cli()
