"""What the report's statistics over seeds cost, with the IQM and the probability of
improvement computed by the report's own functions against scipy's ``trim_mean`` and
rliable's ``probability_of_improvement`` (the baseline: the same numbers, one call each per
resample), side by side in this process, alternating.

    PYTHONPATH=. python bench/report_statistics.py results/thesis-table-seeds/runs [--repeats 2]
"""
from __future__ import annotations

import argparse
import tempfile
import time
from contextlib import contextmanager, redirect_stdout
from io import StringIO
from pathlib import Path
from typing import Iterator

import numpy as np
from rliable import metrics
from scipy import stats

from adhoc_torchrl.experiment import statistics
from adhoc_torchrl.experiment.report import main as report
from adhoc_torchrl.machine import machine_line


def scipy_iqm(scores: np.ndarray, axis: int | None = 0) -> np.ndarray:
    return stats.trim_mean(scores, proportiontocut=0.25, axis=axis)


def rliable_pair_share(x: np.ndarray, y: np.ndarray) -> float:
    return float(metrics.probability_of_improvement(x[:, None], y[:, None]))


@contextmanager
def baseline() -> Iterator[None]:
    """The report with the library functions in place of its own."""
    own = statistics.iqm, statistics.pair_share
    statistics.iqm, statistics.pair_share = scipy_iqm, rliable_pair_share
    try:
        yield
    finally:
        statistics.iqm, statistics.pair_share = own


def timed(runs: Path, out: Path) -> tuple[float, str]:
    start = time.perf_counter()
    with redirect_stdout(StringIO()):
        assert report([str(runs), "--out", str(out)]) == 0
    return time.perf_counter() - start, (out / "report.md").read_text()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path, help="a directory of runs, as adhoc-report takes it")
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    print(machine_line())
    times: dict[str, list[float]] = {"library": [], "own": []}
    with tempfile.TemporaryDirectory() as tmp:
        for repeat in range(args.repeats):
            with baseline():
                seconds, library_md = timed(args.runs, Path(tmp) / f"library{repeat}")
            times["library"].append(seconds)
            seconds, own_md = timed(args.runs, Path(tmp) / f"own{repeat}")
            times["own"].append(seconds)
            assert own_md == library_md, "the report's functions changed a number"
    library, own = min(times["library"]), min(times["own"])
    print(f"report over {args.runs}: library functions {library:.1f} s, own {own:.1f} s (fastest of "
          f"{args.repeats}), library / own = {library / own:.2f}; report.md identical")


if __name__ == "__main__":
    main()
