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

The complete table's page decides 44 contrasts, and at 95% each, a couple would separate by chance
alone. Each verdict is therefore decided again from the same contrasts' t-intervals at
Bonferroni's level, ``1 - 0.05 / m`` over the page's ``m`` contrasts (``family_measure``):
what stands there stands together with 95% confidence.

Writes ``claims.md``: a summary row per claim and goal (its verdict, and at the family
level), then each one's table.
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

from adhoc_torchrl.experiment import report, switch_report
from adhoc_torchrl.experiment.statistics import CONFIDENCE, REPS, Contrast, Estimate, contrast_with_t, t_interval

FINAL, EARLY = 200, 50  # the table's last checkpoint, and the one (c) holds dqn's last against
MARGIN = 0.10  # (a): "comparable" is within this share of plastic's mean steps
HELD, FAILED, NOT_SHOWN = "held", "not held", "not shown"
MET, NOT_MET = "met", "not met"


class ClaimsError(ValueError):
    """Nothing to test; the message is one line."""


Sets = list[list[float]]
Measure = Callable[[Sets, list[float]], Contrast | Estimate]  # (sets, weights) -> an interval a rule reads


@dataclass
class Decision:
    """One row's verdict: ``rule`` over the contrasts it reads, each the (sets, weights) of
    ``statistics.contrast``. Decided with both 95% intervals, and again at the family level
    (``family_measure``) from the same contrasts."""

    rule: Callable[..., str]
    contrasts: list[tuple[Sets, list[float]]]

    def verdict(self, measure: Measure) -> str:
        return self.rule(*(measure(sets, weights) for sets, weights in self.contrasts))


class Answer(NamedTuple):
    """A claim's (or goal's) verdict over its cells, its table (a header of two lines, then a
    row per decision), the decisions, and how the summary reads the rows' verdicts."""

    verdict: str
    lines: list[str]
    decisions: list[Decision]
    combine: Callable[[list[str]], str]

    @property
    def counted(self) -> int:
        """The contrasts its summary verdict reads: every row's, or (d) the first row's."""
        rows = self.decisions[:1] if self.combine is first_k else self.decisions
        return sum(len(d.contrasts) for d in rows)


def family_level(contrasts: int) -> float:
    """Bonferroni's level over ``contrasts``, ``1 - (1 - CONFIDENCE) / contrasts``: at it every
    verdict of the page stands together with ``CONFIDENCE``."""
    return 1 - (1 - CONFIDENCE) / max(contrasts, 1)


def family_measure(contrasts: int) -> Measure:
    """Welch's t-interval at ``family_level``. The bootstrap is left out: 2000 resamples
    leave too few in tails that far out."""
    level = family_level(contrasts)
    return lambda sets, weights: t_interval(sets, weights, level)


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


def _above(e: Contrast | Estimate) -> str:
    """Held where the interval lies above 0, not held where below."""
    return HELD if e.low > 0 else FAILED if e.high < 0 else NOT_SHOWN


def _within(margin: float) -> Callable[[Contrast | Estimate], str]:
    """(a)'s rule: held where the interval lies within ``margin`` either side of 0, not held
    where it lies wholly beyond it."""
    def rule(d: Contrast | Estimate) -> str:
        return HELD if -margin < d.low and d.high < margin else FAILED if d.low > margin or d.high < -margin else NOT_SHOWN
    return rule


def _both_above(*excess: Contrast | Estimate) -> str:
    """(b)'s rule: held where the excess lies above 0 along both paths, not held where below along both."""
    return HELD if all(e.low > 0 for e in excess) else FAILED if all(e.high < 0 for e in excess) else NOT_SHOWN


def _reused(gain: Contrast | Estimate, excess: Contrast | Estimate) -> str:
    """(d)'s rule: ``mcts``'s gain above 0 and above ``dqn``'s; not held where either lies below."""
    return HELD if gain.low > 0 and excess.low > 0 else FAILED if gain.high < 0 or excess.high < 0 else NOT_SHOWN


def first_k(verdicts: list[str]) -> str:
    """(d) over its rows: the verdict at the first ``k`` the runs share."""
    return f"{verdicts[0]} at the first shared k" if verdicts else f"{NOT_SHOWN} (no mcts and dqn switch runs)"


def claim_a(data: dict[tuple, list[float]], seed: int, reps: int) -> Answer:
    lines = ["| team | world | mcts | plastic | mcts - plastic | margin | verdict | the margin it would hold within |",
             "| --- | ---: | ---: | ---: | ---: | ---: | --- | ---: |"]
    decisions, verdicts = [], []
    for team, world in _cells(data, [("mcts", FINAL), ("plastic", FINAL)]):
        mcts, plastic = data[("mcts", team, world, FINAL)], data[("plastic", team, world, FINAL)]
        reference = sum(plastic) / len(plastic)
        decisions.append(Decision(_within(MARGIN * reference), [([mcts, plastic], [1.0, -1.0])]))
        d = contrast_with_t([mcts, plastic], [1.0, -1.0], seed, reps)
        verdicts.append(decisions[-1].rule(d))
        needed = max(abs(d.low), abs(d.high)) / reference  # the smallest share of plastic's steps both intervals lie within
        lines.append(f"| {team} | {world} | {sum(mcts) / len(mcts):.2f} (n = {len(mcts)}) | {reference:.2f} | "
                     f"{d} | ±{MARGIN * reference:.2f} | {verdicts[-1]} | {needed:.0%} |")
    return Answer(overall(verdicts), lines, decisions, overall)


def claim_b(data: dict[tuple, list[float]], seed: int, reps: int) -> Answer:
    agents = ["plastic", "plastic_nn", "mcts_true_team", "mcts"]
    lines = ["| team | world | teammates cost, learned world (mcts - mcts_true_team) | world costs, true team "
             "(mcts_true_team - plastic) | excess | teammates cost, true rules (plastic_nn - plastic) | world costs, "
             "learned team (mcts - plastic_nn) | excess | verdict |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- |"]
    decisions, verdicts = [], []
    for team, world in _cells(data, [(a, FINAL) for a in agents]):
        p, nn, tt, m = (data[(a, team, world, FINAL)] for a in agents)
        # along each path: the teammate model's cost, the world model's, and the excess of the first
        paths = [[([m, tt], [1, -1]), ([tt, p], [1, -1]), ([m, tt, p], [1, -2, 1])],
                 [([nn, p], [1, -1]), ([m, nn], [1, -1]), ([nn, p, m], [2, -1, -1])]]
        shown = [[contrast_with_t(sets, weights, seed, reps) for sets, weights in path] for path in paths]
        decisions.append(Decision(_both_above, [path[2] for path in paths]))
        verdicts.append(_both_above(*(path[2] for path in shown)))
        lines.append(f"| {team} | {world} | " + " | ".join(str(e) for path in shown for e in path) + f" | {verdicts[-1]} |")
    return Answer(overall(verdicts), lines, decisions, overall)


def claim_c(data: dict[tuple, list[float]], seed: int, reps: int) -> Answer:
    lines = [f"| team | world | dqn after {FINAL} | mcts after {EARLY} | difference | mcts after {FINAL} | difference | verdict |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: | --- |"]
    decisions, verdicts = [], []
    for team, world in _cells(data, [("dqn", FINAL), ("mcts", EARLY), ("mcts", FINAL)]):
        dqn, early, final = (data[key] for key in (("dqn", team, world, FINAL), ("mcts", team, world, EARLY),
                                                    ("mcts", team, world, FINAL)))
        decisions.append(Decision(_above, [([dqn, early], [1, -1])]))
        late = contrast_with_t([dqn, early], [1, -1], seed, reps)
        verdicts.append(_above(late))
        lines.append(f"| {team} | {world} | {sum(dqn) / len(dqn):.2f} | {sum(early) / len(early):.2f} | {late} | "
                     f"{sum(final) / len(final):.2f} | {contrast_with_t([dqn, final], [1, -1], seed, reps)} | {verdicts[-1]} |")
    return Answer(overall(verdicts), lines, decisions, overall)


def claim_d(runs: list[dict], seed: int, reps: int) -> Answer:
    rows = {(r["agent"], r["world"], r["switch"], r["k"]): r for r in switch_report.reuse_rows(runs, seed, reps)}
    lines = ["| world | switch | k | mcts gain (fresh - switched) | dqn gain | mcts gain - dqn gain | verdict |",
             "| ---: | --- | ---: | ---: | ---: | ---: | --- |"]
    decisions, verdicts = [], []
    for agent, world, switch, k in sorted(rows, key=lambda key: (key[1], key[2], key[3])):
        other = rows.get(("dqn", world, switch, k))
        if agent != "mcts" or other is None:
            continue
        mine = rows[(agent, world, switch, k)]
        gain = mine["gain"]
        if min(gain.n, other["gain"].n) < 2:  # a gain's n is its smaller set's
            decisions.append(Decision(lambda: NOT_SHOWN + " (one seed)", []))
            verdicts.append(decisions[-1].rule())
            beyond = "-"
        else:
            both = [mine["fresh_runs"], mine["switched_runs"], other["fresh_runs"], other["switched_runs"]]
            decisions.append(Decision(_reused, [([mine["switched_runs"], mine["fresh_runs"]], [-1.0, 1.0]),
                                                (both, [1, -1, -1, 1])]))
            excess = contrast_with_t(both, [1, -1, -1, 1], seed, reps)
            verdicts.append(_reused(gain, excess))
            beyond = str(excess)
        lines.append(f"| {world} | {switch} | {k} | {gain} | {other['gain']} | {beyond} | {verdicts[-1]} |")
    return Answer(first_k(verdicts), lines, decisions, first_k)


def _compare(data: dict[tuple, list[float]], ours: tuple[str, int], theirs: tuple[str, int], seed: int, reps: int,
             verdict_of: Callable[[Contrast | Estimate], str]) -> Answer:
    """A goal's verdict in each cell from the interval of ``ours - theirs`` (each an
    (agent, checkpoint)), with the table of both means and the difference."""
    (a, a_after), (b, b_after) = ours, theirs
    lines = [f"| team | world | {a} after {a_after} | {b} after {b_after} | difference | verdict |",
             "| --- | ---: | ---: | ---: | ---: | --- |"]
    decisions, verdicts = [], []
    for team, world in _cells(data, [ours, theirs]):
        x, y = data[(a, team, world, a_after)], data[(b, team, world, b_after)]
        decisions.append(Decision(verdict_of, [([x, y], [1.0, -1.0])]))
        d = contrast_with_t([x, y], [1.0, -1.0], seed, reps)
        verdicts.append(verdict_of(d))
        lines.append(f"| {team} | {world} | {sum(x) / len(x):.2f} (n = {len(x)}) | {sum(y) / len(y):.2f} | "
                     f"{d} | {verdicts[-1]} |")
    return Answer(overall(verdicts), lines, decisions, overall)


def _not_above(d: Contrast | Estimate) -> str:
    """Met where ours takes no more steps than theirs, as far as the runs can tell."""
    return NOT_MET if d.low > 0 else MET


def _below(d: Contrast | Estimate) -> str:
    """Met where ours takes fewer steps than theirs beyond noise; not shown where the interval holds 0."""
    return MET if d.high < 0 else NOT_MET if d.low > 0 else NOT_SHOWN


def goal_e(data: dict[tuple, list[float]], seed: int, reps: int) -> Answer:
    return _compare(data, ("mcts_plus", FINAL), ("plastic", FINAL), seed, reps, _not_above)


def goal_f(data: dict[tuple, list[float]], seed: int, reps: int) -> Answer:
    return _compare(data, ("mcts_plus", EARLY), ("mcts", FINAL), seed, reps, _not_above)


def goal_g(data: dict[tuple, list[float]], seed: int, reps: int) -> Answer:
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
    answers = [(claim, test, check(data, seed, reps)) for claim, (test, check) in TESTS.items()]
    paths = sorted(p for d in switch_dirs for p in d.rglob("results.json"))
    answers.append((*SWITCH_TEST, claim_d([switch_report.load_run(p) for p in paths], seed, reps)))
    answers += [(goal, test, check(data, seed, reps)) for goal, (test, check) in GOALS.items()]
    contrasts = sum(answer.counted for _, _, answer in answers)
    family = family_measure(contrasts)
    level, widened = f"{CONFIDENCE:.0%}", f"{family_level(contrasts):.3%}"
    out = [f"Each verdict reads its contrasts' {level} bootstrap CI and {level} t-interval, and is decided only "
           f"where both separate. The page's verdicts read {contrasts} contrasts, so some would separate by chance "
           f"alone; the last column decides each again from its t-intervals at {widened} (Bonferroni over the "
           f"{contrasts}): the verdicts that stand there stand all together with {level} confidence. Wider intervals "
           f"only make (e) and (f) easier to meet (met: no interval above 0), so theirs says no more.", "",
           "| claim or goal | test | verdict | at the family level |", "| --- | --- | --- | --- |"]
    sections = []
    for claim, test, answer in answers:
        verdicts = [d.verdict(family) for d in answer.decisions]
        out.append(f"| {claim} | {test} | {answer.verdict} | {answer.combine(verdicts)} |")
        header, rule, *rows = answer.lines
        rows = [f"{header} at the family level |", f"{rule} --- |", *(f"{row} {v} |" for row, v in zip(rows, verdicts))]
        sections += ["", f"## {claim}", "", f"Test: {test}. Each contrast: its {level} bootstrap CI ({reps} resamples), "
                     f"then its {level} t-interval (t); decided only where both separate. Verdict: {answer.verdict}; "
                     f"at the family level: {answer.combine(verdicts)}.", "",
                     *(rows if answer.decisions else ["No cell has every run this test needs."])]
    return "\n".join(out + sections) + "\n"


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
