"""Statistics over training seeds with rliable (Agarwal et al., 2021): per cell the mean and
the interquartile mean (IQM) across seeds of each seed's mean steps to capture, scores
normalised between ``random`` (0) and ``plastic`` (1) aggregated across cells (with their
performance profiles), and the probability that one agent improves on another, each with a
stratified bootstrap CI.

Beside the bootstrap, a cell's mean and a contrast of cells' means get Welch's t-interval
across seeds (``t_interval``). At the table's 3-5 seeds a percentile bootstrap is too narrow:
it resamples only the values seen, with their plug-in spread and no allowance for having
estimated it, so at 3 seeds it lies within the seeds' range. In the normal draws of
``bench/interval_coverage.py`` its 95% intervals of a cell's mean hold the true mean 77% of
the time at 3 seeds and 83% at 5, the t-interval's 94%. The report's headline table and its
curves' bands show the t-interval, the claims decide only where both agree, and the
aggregate over cells adds the t-interval of its mean beside rliable's intervals.

Steps to capture are lower-is-better while rliable's scores are higher-is-better: the
per-cell estimates are of the steps themselves (the mean and the IQM do not depend on the
direction), the normalised score is ``(random - x) / (random - plastic)`` (higher is
better), and the probability of improvement compares negated steps, so ``P(X > Y)`` is the
probability that X captures in fewer steps. The bootstrap draws from numpy's global stream
(rliable's resampling does), which is seeded for each estimate (a cell's from the seed and
the cell's name) and then restored: the same results give the same report.
"""
from __future__ import annotations

import sys
import warnings
import zlib
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator, Sequence

import numpy as np
from scipy import stats

from adhoc_torchrl.experiment.figures import pyplot, save_chart

CONFIDENCE = 0.95
REPS = 2000  # bootstrap resamples per estimate
NORMALISERS = ("random", "plastic")  # the scores 0 and 1
PAIRS = (("mcts", "handcoded"), ("mcts", "dqn"), ("mcts", "plastic_nn"), ("mcts_plus", "mcts"))  # the default improvement pairs


@dataclass
class Estimate:
    """A point estimate with its bootstrap interval, from ``n`` runs."""

    point: float
    low: float
    high: float
    n: int

    def __str__(self) -> str:
        return f"{self.point:.2f} [{self.low:.2f}, {self.high:.2f}]"


@contextmanager
def seeded(seed: int) -> Iterator[None]:
    """numpy's global stream seeded with ``seed`` inside, as it was outside."""
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        yield
    finally:
        np.random.set_state(state)


def rliable_library():
    """``rliable.library``. It imports ``absl.logging``, whose handler keeps the ``sys.stderr`` of
    that moment and closes it when logging is configured again (as Hydra does for every run in
    the process): pointed at the process's own stderr, which it never closes, it leaves every
    other stream open."""
    from absl import logging as absl_logging
    from rliable import library

    absl_logging.get_absl_handler().python_handler.stream = sys.__stderr__
    return library


def interval_estimates(scores: np.ndarray | list[np.ndarray], func: Callable[..., np.ndarray], seed: int,
                       reps: int = REPS) -> tuple[np.ndarray, np.ndarray]:
    """rliable's ``get_interval_estimates`` of one score set (a runs x tasks matrix, or a list of
    arrays resampled independently), seeded: the point estimates and their [2, k] intervals."""
    library = rliable_library()

    with seeded(seed), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # arch's notes on degenerate resamples (one seed, ties)
        points, intervals = library.get_interval_estimates(
            {"x": scores}, func, reps=reps, confidence_interval_size=CONFIDENCE,
            random_state=np.random.RandomState(seed))
    return np.atleast_1d(points["x"]), np.asarray(intervals["x"]).reshape(2, -1)


def iqm(scores: np.ndarray, axis: int | None = 0) -> np.ndarray:
    """The interquartile mean (the 25% trimmed mean) along ``axis`` (``None``: of every value),
    by the same steps as scipy's ``trim_mean``, which rliable's ``aggregate_iqm`` calls, so the
    same numbers, without its per-call checks: a bootstrap calls it thousands of times."""
    a = np.asarray(scores, dtype=float)
    if axis is None:
        a, axis = a.ravel(), 0
    n = a.shape[axis]
    low, high = int(0.25 * n), n - int(0.25 * n)
    kept = [slice(None)] * a.ndim
    kept[axis] = slice(low, high)
    return np.mean(np.partition(a, (low, high - 1), axis)[tuple(kept)], axis=axis)


def _per_task_mean_and_iqm(scores: np.ndarray) -> np.ndarray:
    """Each column's mean, then each column's IQM."""
    return np.concatenate([scores.mean(axis=0), iqm(scores, axis=0)])


def seed_estimates(values: list[float], seed: int, reps: int = REPS) -> dict[str, Estimate]:
    """The ``mean`` and ``iqm`` of one cell's seeds' means, each with its bootstrap CI over the
    seeds (rliable's stratified bootstrap of a single task), and ``t``, the mean with its
    t-interval over the seeds."""
    matrix = np.asarray(values, dtype=float)[:, None]  # runs x 1 task
    points, intervals = interval_estimates(matrix, _per_task_mean_and_iqm, seed, reps)
    out = {name: Estimate(float(points[i]), float(intervals[0, i]), float(intervals[1, i]), len(values))
           for i, name in enumerate(("mean", "iqm"))}
    return out | {"t": t_interval([values], [1.0])}


def cell_seed(seed: int, key: tuple) -> int:
    """The bootstrap seed of one cell: ``seed`` and the cell's key, so that each cell draws a
    stream of its own and its interval stays where it is when other runs join the table."""
    return (seed + zlib.crc32(repr(key).encode())) % 2**32


def cell_estimates(means: dict[tuple, list[float]], seed: int, reps: int = REPS) -> dict[tuple, dict[str, Estimate]]:
    """For each cell (any key) with more than one seed: the ``mean`` and ``iqm`` across its
    seeds' mean steps, with bootstrap CIs, each cell resampled on its own, and ``t``, the mean
    with its t-interval."""
    return {key: seed_estimates(values, cell_seed(seed, key), reps) for key, values in means.items() if len(values) > 1}


def normalised(steps: float, random: float, plastic: float) -> float:
    """``steps`` on the scale where ``random`` scores 0 and ``plastic`` 1 (fewer steps: higher)."""
    return (random - steps) / (random - plastic)


def _iqm_and_mean(*tasks: np.ndarray) -> np.ndarray:
    """The IQM over every run of every task, and the mean of the tasks' means (rliable's
    ``aggregate_iqm`` and ``aggregate_mean`` where each task has its own run count)."""
    return np.array([iqm(np.concatenate(tasks), axis=None), np.mean([task.mean() for task in tasks])])


def aggregate(tasks: list[np.ndarray], seed: int, reps: int = REPS) -> dict[str, Estimate]:
    """The ``iqm`` and ``mean`` of normalised scores across tasks (one array of runs each),
    with stratified bootstrap CIs; every task keeps its runs in every resample."""
    points, intervals = interval_estimates([np.asarray(t, dtype=float) for t in tasks], _iqm_and_mean, seed, reps)
    n = sum(len(t) for t in tasks)
    return {name: Estimate(float(points[i]), float(intervals[0, i]), float(intervals[1, i]), n)
            for i, name in enumerate(("iqm", "mean"))}


def pair_share(x: np.ndarray, y: np.ndarray) -> float:
    """The share of (x, y) pairs with x > y, ties counting half: the Mann-Whitney U over the pair
    count, which is rliable's ``probability_of_improvement`` on one task, without scipy's
    per-call overhead (the bootstrap calls it thousands of times)."""
    above = x[:, None] > y[None, :]
    tied = x[:, None] == y[None, :]
    return float(above.mean() + 0.5 * tied.mean())


def _improvement(*pairs: np.ndarray) -> np.ndarray:
    """P(X > Y) averaged over the tasks, for X's and Y's runs given task by task (x_1, y_1, x_2,
    y_2, ...)."""
    return np.array([np.mean([pair_share(x, y) for x, y in zip(pairs[::2], pairs[1::2])])])


def improvement(x_tasks: list[list[float]], y_tasks: list[list[float]], seed: int, reps: int = REPS) -> Estimate:
    """The probability that X takes fewer steps to capture than Y on a task (X's and Y's seeds'
    mean steps, task by task), averaged over the tasks, with a stratified bootstrap CI."""
    arrays = [-np.asarray(runs, dtype=float) for pair in zip(x_tasks, y_tasks) for runs in pair]
    points, intervals = interval_estimates(arrays, _improvement, seed, reps)
    return Estimate(float(points[0]), float(intervals[0, 0]), float(intervals[1, 0]),
                    max(len(runs) for runs in x_tasks + y_tasks))  # an interval where some task has seeds to resample


def contrast(sets: list[list[float]], weights: list[float], seed: int, reps: int = REPS) -> Estimate:
    """``sum(w * mean(set))`` over independent sets of runs (a difference of means is the
    weights -1, 1), with a bootstrap CI that resamples each set over its own runs; ``n`` is
    the smallest set's size."""
    w = np.asarray(weights, dtype=float)

    def weighted(*arrays: np.ndarray) -> np.ndarray:
        return np.array([float(w @ np.array([a.mean() for a in arrays]))])

    points, intervals = interval_estimates([np.asarray(s, dtype=float) for s in sets], weighted, seed, reps)
    return Estimate(float(points[0]), float(intervals[0, 0]), float(intervals[1, 0]), min(len(s) for s in sets))


def t_interval(sets: list[list[float]], weights: list[float], confidence: float = CONFIDENCE) -> Estimate:
    """``sum(w * mean(set))`` over independent sets of runs with Welch's t-interval: the
    standard error from each set's own variance, Satterthwaite's degrees of freedom (one set:
    Student's interval of its mean). ``n`` is the smallest set's size, which must be 2 or more."""
    arrays = [np.asarray(s, dtype=float) for s in sets]
    n = min(a.size for a in arrays)
    if n < 2:
        raise ValueError(f"a set of {n} run has no spread: a t-interval needs 2 or more in every set")
    point = float(sum(w * a.mean() for w, a in zip(weights, arrays)))
    parts = np.array([w * w * a.var(ddof=1) / a.size for w, a in zip(weights, arrays)])  # each set's share of the variance
    variance = float(parts.sum())
    if variance == 0.0:
        return Estimate(point, point, point, n)
    dof = variance ** 2 / sum(p * p / (a.size - 1) for p, a in zip(parts, arrays))
    half = float(stats.t.ppf(0.5 + confidence / 2, dof)) * variance ** 0.5
    return Estimate(point, point - half, point + half, n)


@dataclass
class Contrast:
    """A contrast's bootstrap CI and its t-interval (``None`` where a set has one run). A
    verdict reads ``low`` and ``high``, the span of the two, so that it is decided only where
    both intervals agree."""

    bootstrap: Estimate
    t: Estimate | None

    @property
    def point(self) -> float:
        return self.bootstrap.point

    @property
    def n(self) -> int:
        return self.bootstrap.n

    @property
    def low(self) -> float:
        return min(self.bootstrap.low, self.t.low) if self.t else self.bootstrap.low

    @property
    def high(self) -> float:
        return max(self.bootstrap.high, self.t.high) if self.t else self.bootstrap.high

    def __str__(self) -> str:
        b, t = self.bootstrap, self.t
        text = f"{b.point:+.2f} [{b.low:+.2f}, {b.high:+.2f}]"
        return text + (f" t [{t.low:+.2f}, {t.high:+.2f}]" if t else "")


def contrast_with_t(sets: list[list[float]], weights: list[float], seed: int, reps: int = REPS) -> Contrast:
    """``sum(w * mean(set))`` with its bootstrap CI and, where every set has two runs or more,
    its t-interval."""
    t = t_interval(sets, weights) if min(len(s) for s in sets) > 1 else None
    return Contrast(contrast(sets, weights, seed, reps), t)


def difference(x_runs: list[float], y_runs: list[float], seed: int, reps: int = REPS) -> Contrast:
    """The mean of ``y_runs`` minus the mean of ``x_runs``, two independent sets of runs."""
    return contrast_with_t([x_runs, y_runs], [-1.0, 1.0], seed, reps)


def score_profile(tasks: list[np.ndarray], taus: np.ndarray, seed: int, reps: int = REPS) -> tuple[np.ndarray, np.ndarray]:
    """rliable's performance profile, its score distribution: at each ``tau`` the share of
    every run of every task whose normalised score exceeds it (runs pooled, as the IQM pools
    them), with stratified bootstrap CIs, each task keeping its runs: the shares and their
    [2, len(taus)] intervals."""
    def shares(*arrays: np.ndarray) -> np.ndarray:
        pooled = np.concatenate(arrays)
        return (pooled[:, None] > taus[None, :]).mean(axis=0)  # runs x taus -> taus

    return interval_estimates(tasks, shares, seed, reps)


def profile_taus(tasks: list[np.ndarray]) -> np.ndarray:
    """The thresholds a profile is drawn over, 101 of them: from just below the worst run,
    where every curve is at 1, to past plastic's 1 and the best run."""
    pooled = np.concatenate(tasks)
    return np.linspace(float(np.floor(pooled.min() * 20) / 20), max(1.05, float(pooled.max())), 101)


def profile_figure(profiles: dict[str, tuple[np.ndarray, np.ndarray]], taus: np.ndarray, colours: dict[str, str],
                   title: str, path: Path) -> Path:
    """rliable's performance-profile plot: per agent the share of runs above each normalised score."""
    plt = pyplot()  # before rliable's plots load pyplot
    from rliable import plot_utils

    fig, ax = plt.subplots(figsize=(6, 3.8))
    plot_utils.plot_performance_profiles(
        {a: p for a, (p, _) in profiles.items()}, taus, performance_profile_cis={a: ci for a, (_, ci) in profiles.items()},
        colors={a: colours.get(a.split()[0], "#333333") for a in profiles}, ax=ax,
        xlabel=r"normalised score $\tau$ (random 0, plastic 1)", ylabel=r"share of runs with score $> \tau$")
    ax.legend(fontsize="x-small", loc="lower left")  # rliable labels each curve by its agent
    ax.set_title(title, fontsize="medium")
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path


def aggregate_figure(estimates: dict[str, dict[str, Estimate]], colours: dict[str, str], title: str, path: Path) -> Path:
    """rliable's interval plot of the IQM and mean normalised score per agent."""
    plt = pyplot()  # before rliable's plots load pyplot
    from rliable import plot_utils

    names = list(estimates)
    points = {a: np.array([estimates[a]["iqm"].point, estimates[a]["mean"].point]) for a in names}
    intervals = {a: np.array([[estimates[a][m].low for m in ("iqm", "mean")],
                              [estimates[a][m].high for m in ("iqm", "mean")]]) for a in names}
    fig, _ = plot_utils.plot_interval_estimates(
        points, intervals, metric_names=["IQM", "Mean"], algorithms=names, row_height=0.5,
        colors={a: colours.get(a.split()[0], "#333333") for a in names},
        xlabel="normalised score (random 0, plastic 1)", xlabel_y_coordinate=-0.15 - 0.6 / len(names))
    fig.suptitle(title, y=1.0 + 0.6 / len(names), fontsize="large")
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path


def improvement_figure(estimates: dict[tuple[str, str], Estimate], title: str, path: Path) -> Path:
    """rliable's probability-of-improvement plot: one bar per (X, Y) pair."""
    plt = pyplot()  # before rliable's plots load pyplot
    from rliable import plot_utils

    points = {f"{x},{y}": e.point for (x, y), e in estimates.items()}
    intervals = {f"{x},{y}": np.array([e.low, e.high]) for (x, y), e in estimates.items()}
    ax = plot_utils.plot_probability_of_improvement(points, intervals, figsize=(5, 0.6 + 0.5 * len(points)),
                                                   xticks=[0, 0.25, 0.5, 0.75, 1], xlabel="P(X takes fewer steps than Y)")
    ax.set_title(title, fontsize="medium")
    ax.figure.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(ax.figure)
    return path


def _label(agent: str, variant: str) -> str:
    return f"{agent} {variant}" if variant else agent


def _ci(e: Estimate) -> str:
    return f"{e.point:.2f} [{e.low:.2f}, {e.high:.2f}]" if e.n > 1 else f"{e.point:.2f} (one run: no interval)"


def seed_section(rows: list[dict], out: Path, colours: dict[str, str], pairs: list[tuple[str, str]] | None = None,
                 seed: int = 0, reps: int = REPS, order: Sequence[str] = ()) -> tuple[str, list[dict]]:
    """The report's statistics over seeds, where a cell has more than one: its markdown (with
    the figures it writes to ``out``) and the CSV's aggregate rows. ``rows`` are the report's
    (one per run and checkpoint); nothing where every cell has one seed. ``order``: the agents'
    order in the final table (others after them, by name)."""
    cells: dict[tuple, list[dict]] = {}
    for r in rows:
        cells.setdefault((r["agent"], r["team"], r["world"], r["variant"], r["after_episodes"]), []).append(r)
    if all(len(runs) == 1 for runs in cells.values()):
        return "", []
    level = f"{CONFIDENCE:.0%}"
    estimates = cell_estimates({key: [r["mean"] for r in runs] for key, runs in cells.items()}, seed, reps)
    lines = ["", "## Across seeds", "", *final_table(cells, estimates, order), "", "### Per cell and checkpoint", "",
             f"Per cell and checkpoint with more than one seed: the mean and the interquartile mean (IQM) across "
             f"seeds of each seed's mean steps to capture (lower is better), each with a {level} stratified "
             f"bootstrap CI ({reps} resamples, rliable), and the mean's {level} t-interval across the seeds (at 3-5 "
             f"seeds the bootstrap's intervals are too narrow for their level: at 3 they lie within the seeds' range). "
             f"Each seed's own t-interval over its episodes is in report.csv.", "",
             "| team | world | agent | variant | after | seeds | mean | mean, t-interval | IQM |",
             "| --- | ---: | --- | --- | ---: | ---: | ---: | ---: | ---: |"]
    csv_rows = []
    in_order = dict.fromkeys((r["agent"], r["team"], r["world"], r["variant"], r["after_episodes"]) for r in rows)
    for key in (k for k in in_order if k in estimates):
        agent, team, world, variant, after = key
        e = estimates[key]
        lines.append(f"| {team} | {world} | {agent} | {variant or '-'} | {after} | {e['mean'].n} | {e['mean']} | "
                     f"[{e['t'].low:.2f}, {e['t'].high:.2f}] | {e['iqm']} |")
        runs = cells[key]
        for kind in ("mean", "t", "iqm"):
            csv_rows.append({"agent": agent, "team": team, "world": world, "variant": variant, "seed": "",
                             "after_episodes": after, "mean": e[kind].point, "low": e[kind].low, "high": e[kind].high,
                             "capped": sum(r["capped"] for r in runs), "episodes": sum(r["episodes"] for r in runs),
                             "confidence": CONFIDENCE, "kind": kind})
    curves = curve_figures(cells, estimates, out, colours)
    lines += ["", f"Learning curves: {', '.join(p.name for p in curves)} (the mean over seeds against training "
              f"episodes, the band its {level} t-interval; an agent of one seed is a dashed line)."]
    lines += normalised_section(cells, out, colours, seed, reps)
    lines += improvement_section(cells, out, pairs, seed, reps)
    return "\n".join(lines) + "\n", csv_rows


TEAM_ORDER = ("greedy", "aware")  # the thesis table's order; other teams after them, by name


def _task_key(task: tuple[str, int]) -> tuple:
    team, world = task
    return world, TEAM_ORDER.index(team) if team in TEAM_ORDER else len(TEAM_ORDER), team


def final_table(cells: dict[tuple, list[dict]], estimates: dict[tuple, dict[str, Estimate]],
                order: Sequence[str] = ()) -> list[str]:
    """The last checkpoint as one table, a row per agent (and variant) and a column per (team,
    world), smallest world first: the mean across seeds with its t-interval across them (the
    estimates of the table below it), or, for one run, the t-interval at the same level over
    its episodes' steps (its results file's own interval where it lacks them), so that one
    table speaks at one level. A learning agent's cell with fewer seeds than the table's most
    says how many. The README's headline table is a copy of it."""
    last = max(key[4] for key in cells)
    final = {key: runs for key, runs in cells.items() if key[4] == last}
    tasks = sorted({(key[1], key[2]) for key in final}, key=_task_key)
    rank = {agent: i for i, agent in enumerate(order)}
    labels = sorted(dict.fromkeys((key[0], key[3]) for key in final),
                    key=lambda label: (rank.get(label[0], len(rank)), label))
    most = max(len(runs) for runs in final.values())
    several = {key[0] for key, runs in cells.items() if len(runs) > 1}
    own_levels = set()  # the levels of one-run cells whose results lack their episodes' steps
    rows = []
    for agent, variant in labels:
        entries = []
        for team, world in tasks:
            key = (agent, team, world, variant, last)
            if key not in final:
                entries.append("")
                continue
            if key in estimates:
                text, n = str(estimates[key]["t"]), estimates[key]["t"].n
            else:
                run, n = final[key][0], 1
                if len(run["steps"]) > 1:
                    text = str(t_interval([run["steps"]], [1.0]))
                else:
                    text = str(Estimate(run["mean"], run["low"], run["high"], 1))
                    own_levels.add(f"{run['confidence']:.0%}")
            entries.append(text + (f" ({n} seed{'s' if n > 1 else ''})" if agent in several and n < most else ""))
        rows.append(f"| `{agent}`{' ' + variant if variant else ''} | " + " | ".join(entries) + " |")
    lacking = (f" ({' or '.join(sorted(own_levels))} where its results file has only its own interval)"
               if own_levels else "")
    return [f"### After {last} training episodes", "",
            f"Mean steps to capture (lower is better): across seeds, the mean with its {CONFIDENCE:.0%} t-interval "
            f"across the seeds (the bootstrap CIs are in the table below); an agent of one seed, the {CONFIDENCE:.0%} "
            f"t-interval over its run's evaluation episodes{lacking}.", "",
            "| agent | " + " | ".join(f"{team} {world}x{world}" for team, world in tasks) + " |",
            "| --- | " + " | ".join("---:" for _ in tasks) + " |", *rows]


def _task_runs(cells: dict[tuple, list[dict]], agent: str, team: str, world: int, after: int) -> list[list[dict]]:
    """The runs of ``agent`` at (team, world, checkpoint), one list per variant."""
    return [runs for (a, t, w, _, c), runs in cells.items() if (a, t, w, c) == (agent, team, world, after)]


def normalised_section(cells: dict[tuple, list[dict]], out: Path, colours: dict[str, str], seed: int,
                       reps: int) -> list[str]:
    """Per agent and checkpoint, the IQM and mean across (team, world) tasks of the normalised
    scores of its seeds, with the figure per checkpoint."""
    tasks: dict[tuple[str, int], list[np.ndarray]] = {}
    for (agent, team, world, variant, after), runs in cells.items():
        if agent in NORMALISERS:
            continue
        bounds = [_task_runs(cells, name, team, world, after) for name in NORMALISERS]
        if any(len(b) != 1 for b in bounds):  # not run there, or in several variants
            continue
        random, plastic = (float(np.mean([r["mean"] for r in b[0]])) for b in bounds)
        if random == plastic:
            continue
        scores = np.array([normalised(r["mean"], random, plastic) for r in runs])
        tasks.setdefault((_label(agent, variant), after), []).append(scores)
    lines = ["", "### Normalised across cells", ""]
    if not tasks:
        return lines + ["No agent shares a team, world and checkpoint with one variant of both random and plastic: "
                        "nothing to normalise by."]
    lines += [f"Each seed's mean steps as `(random - x) / (random - plastic)` with the random and plastic means "
              f"(over their seeds) of the same team, world and checkpoint: random scores 0, plastic 1, higher is "
              f"better. The IQM is over every run of every (team, world) task, the mean over the tasks' means; "
              f"{CONFIDENCE:.0%} stratified bootstrap CIs, each task keeping its runs, and the mean's {CONFIDENCE:.0%} "
              f"t-interval (Welch's, over the tasks' means; where every task has two runs or more). "
              f"Figures: aggregate_<after>.png.",
              "", "| agent | after | tasks | runs | IQM | mean | mean, t-interval |",
              "| --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
    by_checkpoint: dict[int, dict[str, dict[str, Estimate]]] = {}
    for (label, after), scores in tasks.items():
        e = aggregate(scores, seed, reps)
        by_checkpoint.setdefault(after, {})[label] = e
        t = "-"
        if min(len(task) for task in scores) > 1:
            m = t_interval(scores, [1 / len(scores)] * len(scores))  # the mean of the tasks' means
            t = f"[{m.low:.2f}, {m.high:.2f}]"
        lines.append(f"| {label} | {after} | {len(scores)} | {e['iqm'].n} | {_ci(e['iqm'])} | {_ci(e['mean'])} | {t} |")
    for after, estimates in sorted(by_checkpoint.items()):
        aggregate_figure(estimates, colours, f"normalised score after {after} training episodes",
                         out / f"aggregate_{after}.png")
        at = {label: scores for (label, checkpoint), scores in tasks.items() if checkpoint == after}
        taus = profile_taus([s for scores in at.values() for s in scores])
        profile_figure({f"{label} ({len(scores)} tasks)": score_profile(scores, taus, seed, reps)
                        for label, scores in at.items()}, taus, colours,
                       f"performance profiles after {after} training episodes", out / f"profile_{after}.png")
    lines += ["", "Performance profiles: profile_<after>.png, per agent the share of its runs (every seed of every "
              f"task) whose normalised score exceeds each threshold, with {CONFIDENCE:.0%} stratified bootstrap bands: "
              "a curve above another is better at every level of play, not only on average."]
    return lines


def improvement_section(cells: dict[tuple, list[dict]], out: Path, pairs: list[tuple[str, str]] | None, seed: int,
                        reps: int) -> list[str]:
    """The probability of improvement of each pair (the default ``PAIRS`` of agents present,
    then ``pairs``) at each checkpoint both have, over the (team, world) tasks both ran."""
    agents = {key[0] for key in cells}
    wanted = list(dict.fromkeys([p for p in PAIRS if set(p) <= agents] + list(pairs or [])))
    lines = ["", "### Probability of improvement", ""]
    found: dict[int, dict[tuple[str, str], Estimate]] = {}
    table = []
    for x, y in wanted:
        for after in sorted({key[4] for key in cells if key[0] == x}):
            x_tasks, y_tasks = [], []
            for team, world in sorted({(k[1], k[2]) for k in cells if k[0] == x and k[4] == after}):
                xs, ys = _task_runs(cells, x, team, world, after), _task_runs(cells, y, team, world, after)
                if len(xs) == 1 and len(ys) == 1:
                    x_tasks.append([r["mean"] for r in xs[0]])
                    y_tasks.append([r["mean"] for r in ys[0]])
            if x_tasks:
                e = improvement(x_tasks, y_tasks, seed, reps)
                found.setdefault(after, {})[(x, y)] = e
                table.append(f"| {x} | {y} | {after} | {len(x_tasks)} | {_ci(e)} |")
    if not table:
        return lines + ["No pair of agents given or by default (mcts against handcoded, dqn, plastic_nn) ran the "
                        "same tasks."]
    lines += [f"P(X takes fewer steps to capture than Y): on each (team, world) task the chance that a seed of X "
              f"beats a seed of Y (rliable's Mann-Whitney form, ties count half), averaged over the tasks both "
              f"ran; 0.5 is a draw. {CONFIDENCE:.0%} stratified bootstrap CIs over each agent's seeds. "
              f"Figures: improvement_<after>.png.", "",
              "| X | Y | after | tasks | P(X better) |", "| --- | --- | ---: | ---: | ---: |", *table]
    for after, estimates in sorted(found.items()):
        improvement_figure(estimates, f"after {after} training episodes", out / f"improvement_{after}.png")
    return lines


def curve_figures(cells: dict[tuple, list[dict]], estimates: dict[tuple, dict[str, Estimate]], out: Path,
                  colours: dict[str, str]) -> list[Path]:
    """Per (team, world): each agent's mean steps to capture over its seeds against training
    episodes, with the t-interval of that mean as a band (one seed: its own mean, dashed)."""
    plt = pyplot()
    written = []
    for team, world in sorted({(key[1], key[2]) for key in cells}):
        fig, ax = plt.subplots(figsize=(5.5, 3.6))
        lines = dict.fromkeys((a, v) for a, t, w, v, _ in cells if (t, w) == (team, world))
        for agent, variant in lines:
            keys = sorted((k for k in cells if (k[0], k[1], k[2], k[3]) == (agent, team, world, variant)), key=lambda k: k[4])
            xs = [k[4] for k in keys]
            means = [estimates[k]["mean"].point if k in estimates else cells[k][0]["mean"] for k in keys]
            seeds = max(len(cells[k]) for k in keys)
            colour = colours.get(agent)
            ax.plot(xs, means, marker="o", markersize=3, color=colour, linestyle="-" if seeds > 1 else "--",
                    label=f"{_label(agent, variant)} (n = {seeds})")
            banded = [k for k in keys if k in estimates]
            if banded:
                ax.fill_between([k[4] for k in banded], [estimates[k]["t"].low for k in banded],
                                [estimates[k]["t"].high for k in banded], color=colour, alpha=0.2, linewidth=0)
        ax.set_xscale("log")
        ax.set_xlabel("training episodes")
        ax.set_ylabel("mean steps to capture")
        title = f"{team} teammates, {world}x{world} world\nband: {CONFIDENCE:.0%} t-interval of the mean over seeds"
        written.append(save_chart(fig, ax, title, out / f"curve_{team}_{world}.png"))
    return written
