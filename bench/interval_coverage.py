"""How often the report's 95% intervals hold the true value, at the table's seed counts.

Draws many tables from known distributions and counts how often each interval covers the
value it estimates, for the estimates the report and the claims use:

- ``cell``: one cell's mean over ``n`` seeds (``seed_estimates``: rliable's bootstrap and
  the t-interval);
- ``contrast``: ``n`` seeds' mean minus the mean of 100 evaluation episodes of an agent that
  learns nothing, as claim (a) contrasts ``mcts`` with ``plastic`` (``contrast`` and
  ``t_interval``);
- ``aggregate``: the mean over six tasks of their seeds' means, rliable's stratified
  bootstrap (``aggregate``'s ``mean``) and Welch's t-interval, as the normalised section
  pools the cells;
- ``aggregate IQM``: the interquartile mean of every run of the six tasks (``aggregate``'s
  ``iqm``, bootstrap only, as the report gives it), against the distribution's 25% trimmed
  mean;
- ``improvement``: the probability that an agent's seed takes fewer steps than another's,
  averaged over six tasks, both with ``n`` seeds a task (``improvement``, bootstrap only),
  the second agent's seeds drawn 5% slower.

Seeds' means are drawn normal (mean 20, sd 2) and 20 times a lognormal of sigma 0.5 (skewed,
sd about 12); episodes' steps geometric (mean 20), as steps to capture are. The true
improvement is 0.64 for the normal seeds and 0.53 for the lognormal ones.

    PYTHONPATH=. python bench/interval_coverage.py --trials 400

A coverage of ``c`` from ``T`` trials has a standard error of about ``sqrt(c (1 - c) / T)``:
0.011 at 0.95 and 400 trials.
"""
from __future__ import annotations

import argparse

import numpy as np
from scipy.stats import norm

from adhoc_torchrl.experiment.statistics import aggregate, contrast, improvement, seed_estimates, t_interval
from adhoc_torchrl.machine import machine_line

EPISODES, TASKS = 100, 6
NAMES = ("cell bootstrap", "cell t", "contrast bootstrap", "contrast t", "aggregate bootstrap", "aggregate t",
         "aggregate IQM bootstrap", "improvement bootstrap")
SLOWER = 1.05  # the second agent's seeds, against the first's, in ``improvement``
SIGMA = 0.5  # the lognormal's


def draw_seeds(rng: np.random.Generator, shape: str, n: int) -> tuple[np.ndarray, float]:
    """``n`` seeds' means and their distribution's mean."""
    if shape == "normal":
        return rng.normal(20.0, 2.0, n), 20.0
    return 20.0 * rng.lognormal(0.0, SIGMA, n), 20.0 * float(np.exp(SIGMA ** 2 / 2))


def true_iqm(shape: str) -> float:
    """The 25% trimmed mean of the seeds' distribution: twice its mass-weighted mean between
    its quartiles (for the lognormal, E[X; a < X < b] = e^(s^2 / 2) (Phi(ln b / s - s) -
    Phi(ln a / s - s)) at unit scale)."""
    if shape == "normal":
        return 20.0
    z = norm.ppf(0.75)
    return 20.0 * 2.0 * float(np.exp(SIGMA ** 2 / 2) * (norm.cdf(z - SIGMA) - norm.cdf(-z - SIGMA)))


def true_improvement(shape: str) -> float:
    """P(X < Y) for X a seed of the first agent and Y one of the second, ``SLOWER`` times slower."""
    if shape == "normal":  # Y - X ~ N(20 (SLOWER - 1), 2 * 2^2)
        return float(norm.cdf(20.0 * (SLOWER - 1) / (2.0 * np.sqrt(2))))
    return float(norm.cdf(np.log(SLOWER) / (SIGMA * np.sqrt(2))))


def covers(low: float, high: float, truth: float) -> bool:
    return low <= truth <= high


def coverage(shape: str, n: int, trials: int, reps: int) -> dict[str, float]:
    rng = np.random.default_rng(n * 1000 + len(shape))
    hits = dict.fromkeys(NAMES, 0)
    for trial in range(trials):
        seeds, truth = draw_seeds(rng, shape, n)
        cell = seed_estimates(list(seeds), trial, reps)
        hits["cell bootstrap"] += covers(cell["mean"].low, cell["mean"].high, truth)
        hits["cell t"] += covers(cell["t"].low, cell["t"].high, truth)
        episodes = rng.geometric(1 / 20.0, EPISODES).astype(float)  # mean 20
        sets, weights = [list(seeds), list(episodes)], [1.0, -1.0]
        boot, t = contrast(sets, weights, trial, reps), t_interval(sets, weights)
        hits["contrast bootstrap"] += covers(boot.low, boot.high, truth - 20.0)
        hits["contrast t"] += covers(t.low, t.high, truth - 20.0)
        tasks = [draw_seeds(rng, shape, n)[0] for _ in range(TASKS)]
        pooled = aggregate(tasks, trial, reps)
        pooled_t = t_interval(tasks, [1 / TASKS] * TASKS)
        hits["aggregate bootstrap"] += covers(pooled["mean"].low, pooled["mean"].high, truth)
        hits["aggregate t"] += covers(pooled_t.low, pooled_t.high, truth)
        hits["aggregate IQM bootstrap"] += covers(pooled["iqm"].low, pooled["iqm"].high, true_iqm(shape))
        slower = [SLOWER * draw_seeds(rng, shape, n)[0] for _ in range(TASKS)]
        better = improvement([list(t) for t in tasks], [list(t) for t in slower], trial, reps)
        hits["improvement bootstrap"] += covers(better.low, better.high, true_improvement(shape))
    return {name: count / trials for name, count in hits.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=400)
    parser.add_argument("--reps", type=int, default=2000, help="bootstrap resamples per interval (the report's)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[3, 5])
    args = parser.parse_args()
    print(machine_line())
    print(f"coverage of nominal 95% intervals, {args.trials} trials each")
    print("| seeds' means | seeds | " + " | ".join(NAMES) + " |")
    print("| --- | ---: | " + " | ".join("---:" for _ in NAMES) + " |")
    for shape in ("normal", "lognormal"):
        for n in args.seeds:
            found = coverage(shape, n, args.trials, args.reps)
            print(f"| {shape} | {n} | " + " | ".join(f"{found[name]:.3f}" for name in NAMES) + " |", flush=True)


if __name__ == "__main__":
    main()
