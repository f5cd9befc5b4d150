"""The thesis's four claims tested on the several-seeds table and the team-switch runs.

    python -m adhoc_torchrl.experiment.claims TABLE_DIR [--switch DIR ...] [--out DIR]

Each claim is a contrast of mean steps to capture (lower is better) with two intervals:
rliable's bootstrap CI (``statistics.contrast``) and Welch's t-interval
(``statistics.t_interval``), which keeps its coverage at the table's 3-5 seeds where the
bootstrap's is short of it. A learning agent's sample is its seeds' means, so its interval
is across training runs; an agent that learns nothing runs one seed and its sample is that
run's evaluation episodes. A cell whose learning agent has one seed gives no verdict. A
claim holds in a cell only where both intervals separate as the test below says (the
verdict reads the span of the two), fails where both separate the other way, and is "not
shown" otherwise.

- (a) ``mcts`` is comparable to ``plastic``: after ``FINAL`` episodes, the interval of
  ``mcts - plastic`` lies within ``MARGIN`` of ``plastic``'s mean steps either side.
  Fails where it lies wholly beyond the margin. Each cell also gives the margin the claim
  would hold within, for a reader who asks another.
- (b) the gap comes from learning the teammates: after ``FINAL``, along both paths of the
  2x2 (``plastic``, ``plastic_nn``, ``mcts_true_team``, ``mcts``) the teammate model costs
  more steps than the world model (``(mcts - mcts_true_team) - (mcts_true_team - plastic)``
  and ``(plastic_nn - plastic) - (mcts - plastic_nn)``, both intervals above 0). Fails where
  both lie below 0.
- (c) ``dqn`` takes far longer to learn: ``dqn`` after ``FINAL`` episodes still takes more
  steps than ``mcts`` after ``EARLY`` (the interval of the difference above 0): more than
  ``FINAL / EARLY`` times the training. Fails where it lies below 0.
- (d) a modelled task is reused when the team changes, which ``dqn`` cannot do: ``k``
  episodes after the switch, ``mcts``'s gain over a fresh ``mcts`` (fresh minus switched)
  lies above 0, and above ``dqn``'s gain over a fresh ``dqn``. Fails where ``mcts``'s gain
  lies below 0, or below ``dqn``'s. Tested at the first ``k`` the runs share; every ``k`` is
  shown.

Beside the claims, the goals set for ``mcts_plus``, the better learned agent
(docs/learning.md), and its standing against ``mcts``, tested the same way:

- (e) after ``FINAL`` episodes ``mcts_plus`` is within noise of ``plastic``: the interval
  of ``mcts_plus - plastic`` holds 0 (met), else it is above (not met) or below (met: ahead).
- (f) after ``EARLY`` episodes ``mcts_plus`` is at or below ``mcts`` after ``FINAL``: the
  interval of the difference does not lie above 0.
- (g) after ``FINAL`` episodes ``mcts_plus`` is ahead of ``mcts``: the interval of
  ``mcts_plus - mcts`` lies below 0 (met), above it (not met), or holds it (not shown).

Writes ``claims.md``: a summary row per claim and goal, then each one's table.
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

from adhoc_torchrl.experiment import report, switch_report
from adhoc_torchrl.experiment.statistics import CONFIDENCE, REPS, Contrast, contrast_with_t

FINAL, EARLY = 200, 50  # the table's last checkpoint, and the one (c) holds dqn's last against
MARGIN = 0.10  # (a): "comparable" is within this share of plastic's mean steps
HELD, FAILED, NOT_SHOWN = "held", "not held", "not shown"
MET, NOT_MET = "met", "not met"


class ClaimsError(ValueError):
    """Nothing to test; the message is one line."""


def samples(rows: list[dict]) -> dict[tuple, list[float]]:
    """(agent, team, world, after) -> the sample a contrast resamples: the seeds' means of a
    learning agent with more than one seed, the episodes' steps of an agent that learns
    nothing; cells with one seed of a learning agent are left out."""
    cells: dict[tuple, list[dict]] = {}
    for r in rows:
        cells.setdefault((r["agent"], r["team"], r["world"], r["after_episodes"]), []).append(r)
    out = {}
    for key, runs in cells.items():
        if len({r["variant"] for r in runs}) > 1:
            continue  # several experiments in one cell: none of them is the table's
        if len(runs) > 1:
            out[key] = [r["mean"] for r in runs]
        elif not runs[0]["learns"] and runs[0]["steps"]:
            out[key] = [float(s) for s in runs[0]["steps"]]
    return out


def overall(verdicts: list[str]) -> str:
    """A claim (or goal) over its cells: its verdict where every cell gives the same
    decided one, else the count of each."""
    if not verdicts:
        return f"{NOT_SHOWN} (no cell has the runs)"
    if all(v == verdicts[0] for v in verdicts) and verdicts[0] != NOT_SHOWN:
        return f"{verdicts[0]} in all {len(verdicts)} cells"
    counts = ", ".join(f"{verdict} in {verdicts.count(verdict)}" for verdict in (HELD, FAILED, MET, NOT_MET, NOT_SHOWN)
                       if verdict in verdicts)
    undecided = "" if set(verdicts) <= {MET, NOT_MET} else f"{NOT_SHOWN} as a whole: "  # a goal counts its cells
    return f"{undecided}{counts} of {len(verdicts)} cells"


def _cells(data: dict[tuple, list[float]], agents: list[tuple[str, int]]) -> list[tuple[str, int]]:
    """The (team, world) cells where every (agent, checkpoint) has a sample."""
    found = {(t, w) for (_, t, w, _) in data}
    return sorted(c for c in found if all((a, *c, after) in data for a, after in agents))


def claim_a(data: dict[tuple, list[float]], seed: int, reps: int) -> tuple[str, list[str]]:
    lines = ["| team | world | mcts | plastic | mcts - plastic | margin | verdict | the margin it would hold within |",
             "| --- | ---: | ---: | ---: | ---: | ---: | --- | ---: |"]
    verdicts = []
    for team, world in _cells(data, [("mcts", FINAL), ("plastic", FINAL)]):
        mcts, plastic = data[("mcts", team, world, FINAL)], data[("plastic", team, world, FINAL)]
        d = contrast_with_t([mcts, plastic], [1.0, -1.0], seed, reps)
        reference, margin = sum(plastic) / len(plastic), MARGIN * sum(plastic) / len(plastic)
        verdict = HELD if -margin < d.low and d.high < margin else FAILED if d.low > margin or d.high < -margin else NOT_SHOWN
        verdicts.append(verdict)
        needed = max(abs(d.low), abs(d.high)) / reference  # the smallest share of plastic's steps both intervals lie within
        lines.append(f"| {team} | {world} | {sum(mcts) / len(mcts):.2f} (n = {len(mcts)}) | {reference:.2f} | "
                     f"{d} | ±{margin:.2f} | {verdict} | {needed:.0%} |")
    return overall(verdicts), lines


def claim_b(data: dict[tuple, list[float]], seed: int, reps: int) -> tuple[str, list[str]]:
    agents = ["plastic", "plastic_nn", "mcts_true_team", "mcts"]
    lines = ["| team | world | teammates cost, learned world (mcts - mcts_true_team) | world costs, true team "
             "(mcts_true_team - plastic) | excess | teammates cost, true rules (plastic_nn - plastic) | world costs, "
             "learned team (mcts - plastic_nn) | excess | verdict |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- |"]
    verdicts = []
    for team, world in _cells(data, [(a, FINAL) for a in agents]):
        p, nn, tt, m = (data[(a, team, world, FINAL)] for a in agents)
        paths = [
            [contrast_with_t([m, tt], [1, -1], seed, reps), contrast_with_t([tt, p], [1, -1], seed, reps),
             contrast_with_t([m, tt, p], [1, -2, 1], seed, reps)],
            [contrast_with_t([nn, p], [1, -1], seed, reps), contrast_with_t([m, nn], [1, -1], seed, reps),
             contrast_with_t([nn, p, m], [2, -1, -1], seed, reps)],
        ]
        excess = [path[2] for path in paths]
        verdict = HELD if all(e.low > 0 for e in excess) else FAILED if all(e.high < 0 for e in excess) else NOT_SHOWN
        verdicts.append(verdict)
        lines.append(f"| {team} | {world} | " + " | ".join(str(e) for path in paths for e in path) + f" | {verdict} |")
    return overall(verdicts), lines


def claim_c(data: dict[tuple, list[float]], seed: int, reps: int) -> tuple[str, list[str]]:
    lines = [f"| team | world | dqn after {FINAL} | mcts after {EARLY} | difference | mcts after {FINAL} | difference | verdict |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: | --- |"]
    verdicts = []
    for team, world in _cells(data, [("dqn", FINAL), ("mcts", EARLY), ("mcts", FINAL)]):
        dqn, early, final = (data[key] for key in (("dqn", team, world, FINAL), ("mcts", team, world, EARLY),
                                                    ("mcts", team, world, FINAL)))
        late = contrast_with_t([dqn, early], [1, -1], seed, reps)
        verdict = HELD if late.low > 0 else FAILED if late.high < 0 else NOT_SHOWN
        verdicts.append(verdict)
        lines.append(f"| {team} | {world} | {sum(dqn) / len(dqn):.2f} | {sum(early) / len(early):.2f} | {late} | "
                     f"{sum(final) / len(final):.2f} | {contrast_with_t([dqn, final], [1, -1], seed, reps)} | {verdict} |")
    return overall(verdicts), lines


def claim_d(runs: list[dict], seed: int, reps: int) -> tuple[str, list[str]]:
    rows = {(r["agent"], r["world"], r["switch"], r["k"]): r for r in switch_report.reuse_rows(runs, seed, reps)}
    lines = ["| world | switch | k | mcts gain (fresh - switched) | dqn gain | mcts gain - dqn gain | verdict |",
             "| ---: | --- | ---: | ---: | ---: | ---: | --- |"]
    first = None
    for agent, world, switch, k in sorted(rows, key=lambda key: (key[1], key[2], key[3])):
        other = rows.get(("dqn", world, switch, k))
        if agent != "mcts" or other is None:
            continue
        mine = rows[(agent, world, switch, k)]
        gain = mine["gain"]
        if min(gain.n, other["gain"].n) < 2:  # a gain's n is its smaller set's
            verdict, beyond = NOT_SHOWN + " (one seed)", "-"
        else:
            excess = contrast_with_t([mine["fresh_runs"], mine["switched_runs"], other["fresh_runs"],
                                      other["switched_runs"]], [1, -1, -1, 1], seed, reps)
            verdict = HELD if gain.low > 0 and excess.low > 0 else FAILED if gain.high < 0 or excess.high < 0 else NOT_SHOWN
            beyond = str(excess)
        first = first or verdict
        lines.append(f"| {world} | {switch} | {k} | {gain} | {other['gain']} | {beyond} | {verdict} |")
    return (f"{first} at the first shared k" if first else f"{NOT_SHOWN} (no mcts and dqn switch runs)"), lines


def _compare(data: dict[tuple, list[float]], ours: tuple[str, int], theirs: tuple[str, int], seed: int, reps: int,
             verdict_of: Callable[[Contrast], str]) -> tuple[str, list[str]]:
    """A goal's verdict in each cell from the interval of ``ours - theirs`` (each an
    (agent, checkpoint)), with the table of both means and the difference."""
    (a, a_after), (b, b_after) = ours, theirs
    lines = [f"| team | world | {a} after {a_after} | {b} after {b_after} | difference | verdict |",
             "| --- | ---: | ---: | ---: | ---: | --- |"]
    verdicts = []
    for team, world in _cells(data, [ours, theirs]):
        x, y = data[(a, team, world, a_after)], data[(b, team, world, b_after)]
        d = contrast_with_t([x, y], [1.0, -1.0], seed, reps)
        verdicts.append(verdict_of(d))
        lines.append(f"| {team} | {world} | {sum(x) / len(x):.2f} (n = {len(x)}) | {sum(y) / len(y):.2f} | "
                     f"{d} | {verdicts[-1]} |")
    return overall(verdicts), lines


def _not_above(d: Contrast) -> str:
    """Met where ours takes no more steps than theirs, as far as the runs can tell."""
    return NOT_MET if d.low > 0 else MET


def _below(d: Contrast) -> str:
    """Met where ours takes fewer steps than theirs beyond noise; not shown where the interval holds 0."""
    return MET if d.high < 0 else NOT_MET if d.low > 0 else NOT_SHOWN


def goal_e(data: dict[tuple, list[float]], seed: int, reps: int) -> tuple[str, list[str]]:
    return _compare(data, ("mcts_plus", FINAL), ("plastic", FINAL), seed, reps, _not_above)


def goal_f(data: dict[tuple, list[float]], seed: int, reps: int) -> tuple[str, list[str]]:
    return _compare(data, ("mcts_plus", EARLY), ("mcts", FINAL), seed, reps, _not_above)


def goal_g(data: dict[tuple, list[float]], seed: int, reps: int) -> tuple[str, list[str]]:
    return _compare(data, ("mcts_plus", FINAL), ("mcts", FINAL), seed, reps, _below)


TESTS = {
    "(a) the learned agent is comparable to PLASTIC-Model": (
        f"after {FINAL} episodes, mcts - plastic within ±{MARGIN:.0%} of plastic's mean steps", claim_a),
    "(b) the gap comes from learning the teammates": (
        f"after {FINAL} episodes, the teammate model costs more steps than the world model on both paths of the 2x2",
        claim_b),
    "(c) DQN takes far longer to learn": (f"dqn after {FINAL} episodes takes more steps than mcts after {EARLY}", claim_c),
}
GOALS = {
    "(e) mcts_plus within noise of PLASTIC-Model": (
        f"after {FINAL} episodes, the interval of mcts_plus - plastic holds 0 or lies below it", goal_e),
    "(f) mcts_plus learns faster than mcts": (
        f"mcts_plus after {EARLY} episodes at or below mcts after {FINAL}: the interval of the difference not above 0",
        goal_f),
    "(g) mcts_plus ahead of mcts": (
        f"after {FINAL} episodes, the interval of mcts_plus - mcts lies below 0", goal_g),
}
SWITCH_TEST = ("(d) the modelled task is reused when the team changes, which DQN cannot do",
               "k episodes after the switch, mcts's gain over a fresh mcts above 0 and above dqn's")


def write(table: Path, switch_dirs: list[Path], seed: int = 0, reps: int = REPS) -> str:
    data = samples(report.collect(table))
    answers = [(claim, test, *check(data, seed, reps)) for claim, (test, check) in TESTS.items()]
    paths = sorted(p for d in switch_dirs for p in d.rglob("results.json"))
    answers.append((*SWITCH_TEST, *claim_d([switch_report.load_run(p) for p in paths], seed, reps)))
    answers += [(goal, test, *check(data, seed, reps)) for goal, (test, check) in GOALS.items()]
    level = f"{CONFIDENCE:.0%}"
    out = ["| claim or goal | test | verdict |", "| --- | --- | --- |"]
    out += [f"| {claim} | {test} | {verdict} |" for claim, test, verdict, _ in answers]
    for claim, test, verdict, lines in answers:
        rows = lines if len(lines) > 2 else ["No cell has every run this test needs."]
        out += ["", f"## {claim}", "", f"Test: {test}. Each contrast: its {level} bootstrap CI ({reps} resamples), then "
                f"its {level} t-interval (t); decided only where both separate. Verdict: {verdict}.", "",
                *rows]
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m adhoc_torchrl.experiment.claims", description=__doc__.splitlines()[0])
    parser.add_argument("table", type=Path, help="the several-seeds table's runs (or its published runs/)")
    parser.add_argument("--switch", type=Path, nargs="*", default=[], help="run directories of the team-switch study")
    parser.add_argument("--out", type=Path, default=None, help="where claims.md goes (default: the table's directory)")
    args = parser.parse_args(argv)
    try:
        missing = next((d for d in [args.table, *args.switch] if not d.is_dir()), None)
        if missing is not None:
            raise ClaimsError(f"{missing} is not a directory")
        text = write(args.table, args.switch)
    except (ClaimsError, report.ReportError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    out = args.out or args.table
    out.mkdir(parents=True, exist_ok=True)
    (out / "claims.md").write_text(text)
    print(text)
    print(f"wrote {out / 'claims.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
