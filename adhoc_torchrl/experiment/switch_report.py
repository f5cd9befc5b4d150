"""The team-switch experiment's figure and numbers, from its run directories.

    python -m adhoc_torchrl.experiment.switch_report RUN_OR_SWEEP_DIR ... [--out DIR]

Reads each run's ``results.json`` and TensorBoard events below the directories given:
runs under ``train.team_schedule`` (the switched agents) and runs with one team (fresh
agents, which start with a team a switched run meets later). For every switch, at
episode ``E`` to team ``T``, a switched run has recovered at the first checkpoint after
``E`` whose mean steps lie at or under the reference's interval top. The reference is
the run's own last checkpoint with ``T`` before ``E`` where it met ``T`` before (back to
its level), else the final checkpoint of a fresh run with ``T`` in the same world (the
level a new agent reaches with that team). A fresh run's own recovery is the first of
its checkpoints under its final interval's top: the count it is compared with.

Writes ``switch.md`` (one row per run and switch: recovery in episodes; the world
model's held-out exact-next-state share over the ``WINDOW`` episodes before and after
the switch; the library's spawns in the new team's phase and, back to a team met
before, the episodes until its belief in that team's model is above 0.9) and ``switch.png`` (scores by checkpoint, with the fresh runs
drawn from the switch on; the world model's held-out accuracy; the library's belief).

Where several seeds ran, it adds the reuse section to ``switch.md`` and ``reuse.png``: for
each agent, world and first switch (at ``E`` to ``T``), the switched runs' mean steps ``k``
episodes into ``T`` (their checkpoint ``E + k``) beside the fresh runs' of the same agent
after ``k`` episodes with ``T``, each as the mean over seeds with its t-interval, and the
gain (fresh minus switched: steps the task learned before the switch saves) with its
bootstrap CI and its t-interval (``statistics.Contrast``), told only where both agree.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from adhoc_torchrl.experiment.figures import pyplot
from adhoc_torchrl.experiment.statistics import CONFIDENCE, REPS, Contrast, Estimate, difference, t_interval

WINDOW = 10  # episodes either side of a switch for the world model's accuracy, and the curves' moving average


class SwitchReportError(ValueError):
    """Nothing to report; the message is one line."""


def scalars(run_dir: Path) -> dict[str, dict[int, float]]:
    """Every scalar tag the run wrote to TensorBoard: tag -> {step: value}."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    tags: dict[str, dict[int, float]] = {}
    for events in sorted((run_dir / "tensorboard").glob("events.out.tfevents.*")):
        accumulator = EventAccumulator(str(events), size_guidance={"scalars": 0})
        accumulator.Reload()
        for tag in accumulator.Tags()["scalars"]:
            tags.setdefault(tag, {}).update({e.step: e.value for e in accumulator.Scalars(tag)})
    return tags


def load_run(results_path: Path) -> dict:
    results = json.loads(results_path.read_text())
    schedule = results["config"]["train"].get("team_schedule") or []
    switches, start = [], 0
    for (team, episodes), (following, _) in zip(schedule, schedule[1:]):
        start += int(episodes)
        switches.append((start, str(following)))
    return {
        "name": results_path.parent.name, "agent": results["agent"], "world": int(results["world"]),
        "seed": results.get("seed"), "team": results["team"],
        "first_team": str(schedule[0][0]) if schedule else results["team"], "switches": switches,
        "evaluations": results["evaluations"],
        "scalars": scalars(results_path.parent) if switches else {},  # only the switched runs' are drawn
    }


def fresh_reference(runs: list[dict], run: dict, team: str) -> dict | None:
    """The fresh run a switch of ``run`` to ``team`` is measured against: one with that team
    in the same world, of the same agent and seed where there is one, else of the same agent,
    else any (a library agent's fresh counterpart is the agent it extends)."""
    fresh = [r for r in runs if not r["switches"] and (r["world"], r["team"]) == (run["world"], team)]
    for matches in (lambda r: (r["agent"], r["seed"]) == (run["agent"], run["seed"]),
                    lambda r: r["agent"] == run["agent"], lambda r: True):
        found = [r for r in fresh if matches(r)]
        if found:
            return found[0]
    return None


def latest(evaluations: list[dict]) -> dict:
    """The evaluation of the last checkpoint."""
    return max(evaluations, key=lambda e: e["after_episodes"])


def recovered_after(evaluations: list[dict], start: int, ceiling: float) -> int | None:
    """Episodes after ``start`` to the first checkpoint after it scoring at or under ``ceiling``."""
    for e in sorted(evaluations, key=lambda e: e["after_episodes"]):
        if e["after_episodes"] > start and e["mean"] <= ceiling:
            return e["after_episodes"] - start
    return None


def window_mean(series: dict[int, float], first: int, last: int) -> float | None:
    values = [v for step, v in series.items() if first <= step <= last]
    return sum(values) / len(values) if values else None


def switch_rows(runs: list[dict]) -> list[dict]:
    rows = []
    for run in runs:
        if not run["switches"]:
            final = latest(run["evaluations"])
            rows.append({"run": run["name"], "agent": run["agent"], "switch": f"fresh with {run['team']}",
                         "reference": final["high"], "recovery": recovered_after(run["evaluations"], 0, final["high"])})
            continue
        met = {run["first_team"]: 0}
        world = run["scalars"].get("heldout/world/predator_exact", {})
        spawned = run["scalars"].get("library/spawned", {})
        current = run["scalars"].get("library/current", {})
        ends = [e for e, _ in run["switches"]][1:] + [max(world, default=0)]
        for (episode, team), end in zip(run["switches"], ends):
            recognised = None
            if team in met and current:
                # the model planned with when this team last played, and when the belief in it is back above 0.9
                model = int(current.get(episode_before(met, team, run["switches"]), -1))
                belief = run["scalars"].get(f"library/belief_{model}", {})
                recognised = next((s - episode for s in sorted(belief) if episode < s <= end and belief[s] > 0.9), None)
            if team in met:
                before = [e for e in run["evaluations"] if e.get("team") == team and e["after_episodes"] <= episode]
                reference = latest(before)["high"] if before else None
            else:
                other = fresh_reference(runs, run, team)
                reference = latest(other["evaluations"])["high"] if other else None
            met[team] = episode
            rows.append({
                "run": run["name"], "agent": run["agent"], "switch": f"to {team} after {episode}",
                "reference": reference,
                "recovery": None if reference is None else recovered_after(run["evaluations"], episode, reference),
                "world_before": window_mean(world, episode - WINDOW + 1, episode),
                "world_after": window_mean(world, episode + 1, episode + WINDOW),
                "spawns": sum(v for s, v in spawned.items() if episode < s <= end) if spawned else None,
                "recognised": recognised,
            })
    return rows


def episode_before(met: dict[str, int], team: str, switches: list[tuple[int, str]]) -> int:
    """The last training episode ``team`` played before its latest return: the end of its
    previous phase (``met`` holds each team's latest start)."""
    starts = sorted([0, *(e for e, _ in switches)])
    later = [s for s in starts if s > met[team]]
    return later[0] if later else met[team]


def mean_over_seeds(values: list[float]) -> Estimate:
    """The mean of the seeds' means with its t-interval (none from one seed)."""
    if len(values) == 1:
        return Estimate(values[0], math.nan, math.nan, 1)
    return t_interval([values], [1.0])


def verdict(gain: Contrast) -> str:
    """What the gain's intervals say: the switched agent ahead, behind, or neither."""
    if gain.n < 2:
        return "one seed: not shown"
    if gain.low > 0:
        return "fewer steps after the switch"
    if gain.high < 0:
        return "more steps after the switch"
    return "within noise"


def reuse_rows(runs: list[dict], seed: int = 0, reps: int = REPS) -> list[dict]:
    """Per agent, world and first switch (``E`` to ``T``), and per ``k`` at which both a
    switched run (checkpoint ``E + k``, playing ``T``) and a fresh run of the same agent with
    ``T`` (checkpoint ``k``) were evaluated: both means over seeds and the gain, fresh minus
    switched, the means with their t-intervals and the gain a ``Contrast``, and the seeds'
    means behind them."""
    groups: dict[tuple, list[dict]] = {}
    for run in runs:
        if run["switches"]:
            groups.setdefault((run["agent"], run["world"], *run["switches"][0]), []).append(run)
    rows = []
    for (agent, world, start, team), switched in groups.items():
        fresh = [r for r in runs if not r["switches"] and (r["agent"], r["world"], r["team"]) == (agent, world, team)]
        after: dict[int, tuple[list[float], list[float]]] = {}
        for run in switched:
            for e in run["evaluations"]:
                if e["after_episodes"] > start and e.get("team", team) == team:
                    after.setdefault(e["after_episodes"] - start, ([], []))[0].append(e["mean"])
        for run in fresh:
            for e in run["evaluations"]:
                if e["after_episodes"] in after:
                    after[e["after_episodes"]][1].append(e["mean"])
        for k, (moved, new) in sorted(after.items()):
            if new:
                rows.append({"agent": agent, "world": world, "switch": f"to {team} after {start}", "k": k,
                             "switched_runs": moved, "fresh_runs": new, "switched": mean_over_seeds(moved),
                             "fresh": mean_over_seeds(new), "gain": difference(moved, new, seed, reps)})
    return rows


def _estimate(e: Estimate | Contrast) -> str:
    return f"{e.point:.2f} (one seed)" if e.n < 2 else f"{e} (n = {e.n})"


def reuse_markdown(rows: list[dict], reps: int = REPS) -> str:
    lines = ["", "## Reuse across seeds", "",
             f"k episodes into the new team: the switched runs' mean steps at their checkpoint E + k beside the "
             f"fresh runs' (the same agent with that team from the start) after k, each the mean over seeds with its "
             f"{CONFIDENCE:.0%} t-interval, and the gain, fresh minus switched (positive: the task learned before "
             f"the switch saves steps), with its {CONFIDENCE:.0%} bootstrap CI ({reps} resamples, each set of seeds "
             f"resampled on its own) and then its t-interval (t); a verdict only where both exclude 0.", "",
             "| agent | world | switch | k | switched | fresh | gain (fresh - switched) | verdict |",
             "| --- | ---: | --- | ---: | ---: | ---: | ---: | --- |"]
    for r in rows:
        lines.append(f"| {r['agent']} | {r['world']} | {r['switch']} | {r['k']} | {_estimate(r['switched'])} | "
                     f"{_estimate(r['fresh'])} | {_estimate(r['gain'])} | {verdict(r['gain'])} |")
    return "\n".join(lines) + "\n"


def reuse_figure(rows: list[dict], path: Path) -> None:
    """Per world and switch: each agent's switched (solid) and fresh (dashed) mean steps
    against episodes with the new team, with their CI bands."""
    plt = pyplot()
    panels = list(dict.fromkeys((r["world"], r["switch"]) for r in rows))
    fig, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 3.8), squeeze=False)
    for ax, (world, switch) in zip(axes[0], panels):
        agents = list(dict.fromkeys(r["agent"] for r in rows if (r["world"], r["switch"]) == (world, switch)))
        for i, agent in enumerate(agents):
            mine = [r for r in rows if (r["agent"], r["world"], r["switch"]) == (agent, world, switch)]
            ks = [r["k"] for r in mine]
            for kind, style in (("switched", "-"), ("fresh", "--")):
                estimates = [r[kind] for r in mine]
                ax.plot(ks, [e.point for e in estimates], style, marker="o", ms=3, color=f"C{i}", label=f"{agent} {kind}")
                ax.fill_between(ks, [e.low for e in estimates], [e.high for e in estimates], color=f"C{i}", alpha=0.15,
                                linewidth=0)
        ax.set_xscale("log")
        ax.set_xlabel("training episodes with the new team")
        ax.set_ylabel(f"mean steps to capture over seeds\n(band: {CONFIDENCE:.0%} t-interval)")
        ax.set_title(f"{world}x{world}, {switch}", fontsize="medium")
        ax.legend(fontsize="x-small")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _show(value, digits: int = 3) -> str:
    if value is None:
        return "-"
    return f"{value:.{digits}f}" if isinstance(value, float) else str(value)


def markdown(rows: list[dict]) -> str:
    lines = ["| run | agent | switch | reference (steps) | recovered after (episodes) | world exact before | after | "
             "spawns | belief > 0.9 after (episodes) |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        recovery = "not by the last checkpoint" if r["recovery"] is None and r["reference"] is not None else _show(r["recovery"])
        lines.append(f"| {r['run']} | {r['agent']} | {r['switch']} | {_show(r['reference'], 2)} | {recovery} | "
                     f"{_show(r.get('world_before'))} | {_show(r.get('world_after'))} | {_show(r.get('spawns'), 0)} | "
                     f"{_show(r.get('recognised'))} |")
    return "\n".join(lines) + "\n"


def moving_average(series: dict[int, float]) -> tuple[list[int], list[float]]:
    steps = sorted(series)
    values = [series[s] for s in steps]
    averaged = [sum(values[max(0, i - WINDOW + 1) : i + 1]) / (i + 1 - max(0, i - WINDOW + 1)) for i in range(len(values))]
    return steps, averaged


def figure(runs: list[dict], path: Path) -> None:
    plt = pyplot()
    switched = [r for r in runs if r["switches"]]
    library = [r for r in switched if any(t.startswith("library/belief_") for t in r["scalars"])]
    fig, axes = plt.subplots(1, 2 + bool(library), figsize=(5.2 * (2 + bool(library)), 3.8))
    scores, world_ax = axes[0], axes[1]
    first_switch = {r["world"]: r["switches"][0] for r in switched}
    colour = {run["name"]: f"C{i % 10}" for i, run in enumerate(runs)}  # one colour a run on every panel
    for run in runs:
        evaluations = sorted(run["evaluations"], key=lambda e: e["after_episodes"])
        offset, label = 0, run["name"]
        if not run["switches"] and run["world"] in first_switch and first_switch[run["world"]][1] == run["team"]:
            offset, label = first_switch[run["world"]][0], f"{run['name']}: fresh, drawn from the switch"
        xs = [e["after_episodes"] + offset for e in evaluations]
        scores.plot(xs, [e["mean"] for e in evaluations], marker="o", ms=3, label=label, color=colour[run["name"]])
        scores.fill_between(xs, [e["low"] for e in evaluations], [e["high"] for e in evaluations], alpha=0.15,
                            color=colour[run["name"]])
        if run["switches"]:
            world_ax.plot(*moving_average(run["scalars"].get("heldout/world/predator_exact", {})), label=run["name"],
                          color=colour[run["name"]])
    for ax in axes:
        for episode, team in switched[0]["switches"] if switched else []:
            ax.axvline(episode, color="grey", ls="--", lw=0.8)
            ax.text(episode, 1.0, f" {team}", transform=ax.get_xaxis_transform(), fontsize="x-small", va="top")
        ax.set_xlabel("training episodes")
    scores.set_ylabel("steps to capture (90% interval)")
    scores.legend(fontsize="x-small")
    world_ax.set_ylabel(f"world model: held-out exact next state\n(moving mean of {WINDOW} episodes)")
    world_ax.legend(fontsize="x-small")
    if library:
        belief_ax = axes[2]
        for run in library:
            beliefs = sorted((t for t in run["scalars"] if t.startswith("library/belief_")), key=lambda t: int(t.split("_")[-1]))
            for tag in beliefs:
                series = run["scalars"][tag]
                belief_ax.plot(sorted(series), [series[s] for s in sorted(series)], label=f"{run['name']}: model {tag.split('_')[-1]}")
        belief_ax.set_ylabel("belief in each teammate model")
        belief_ax.set_ylim(-0.02, 1.02)
        belief_ax.legend(fontsize="x-small")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m adhoc_torchrl.experiment.switch_report", description=__doc__.splitlines()[0])
    parser.add_argument("dirs", type=Path, nargs="+", help="run or sweep directories")
    parser.add_argument("--out", type=Path, default=None, help="where to write (default: the first directory)")
    args = parser.parse_args(argv)
    try:
        paths = sorted(p for d in args.dirs for p in d.rglob("results.json"))
        runs = [load_run(p) for p in paths]
        if not any(r["switches"] for r in runs):
            raise SwitchReportError(f"no run under {', '.join(map(str, args.dirs))} has a train.team_schedule")
    except (SwitchReportError, OSError, KeyError, json.JSONDecodeError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    out = args.out or args.dirs[0]
    out.mkdir(parents=True, exist_ok=True)
    table = markdown(switch_rows(runs))
    written = [out / "switch.md", out / "switch.png"]
    reuse = reuse_rows(runs)
    if any(r["gain"].n > 1 for r in reuse):
        table += reuse_markdown(reuse)
        reuse_figure(reuse, out / "reuse.png")
        written.append(out / "reuse.png")
    (out / "switch.md").write_text(table)
    figure(runs, out / "switch.png")
    print(table)
    print(f"wrote {', '.join(map(str, written))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
