"""The report's statistics over seeds (adhoc_torchrl/experiment/statistics.py), on results
trees of runs with known means: the estimates are rliable's and numpy's, the normalisation
puts random at 0 and plastic at 1, the probability of improvement tells a better agent from a
copy, the bootstrap is seeded, and a report of one seed per cell has none of it."""
import csv
import json
from pathlib import Path

import numpy as np
import pytest
from rliable import metrics
from scipy import stats

from adhoc_torchrl.experiment import statistics
from adhoc_torchrl.experiment.report import main as report
from test_report import write_run

@pytest.fixture(autouse=True)
def few_resamples(monkeypatch):
    """Fewer resamples where the intervals' precision is not what a test checks."""
    monkeypatch.setattr(statistics, "REPS", 300)


MCTS = [(10.0, 8.0), (11.0, 9.0), (12.0, 7.0), (13.0, 6.0), (40.0, 30.0)]  # seed 4 an outlier: the IQM leaves it out


def write_table(root, teams=("greedy",)):
    """mcts with five seeds, dqn with three, random and plastic with one, per team."""
    for team in teams:
        for seed, means in enumerate(MCTS):
            write_run(root, f"mcts_{team}_{seed}", seed=seed, means=means, agent="mcts", team=team)
        for seed, means in enumerate([(30.0, 20.0), (32.0, 22.0), (31.0, 24.0)]):
            write_run(root, f"dqn_{team}_{seed}", seed=seed, means=means, agent="dqn", team=team)
        write_run(root, f"random_{team}", means=(50.0, 50.0), agent="random", team=team)
        write_run(root, f"plastic_{team}", means=(10.0, 6.0), agent="plastic", team=team)


def aggregate_rows(root):
    with (root / "report.csv").open() as f:
        return {(r["agent"], r["team"], int(r["after_episodes"]), r["kind"]): r for r in csv.DictReader(f)
                if r["kind"] != "seed"}


def test_a_cell_s_mean_and_iqm_across_seeds_are_rliable_s_with_their_bootstrap_intervals(tmp_path):
    write_table(tmp_path)
    assert report([str(tmp_path), "--reps", "2000"]) == 0
    rows = aggregate_rows(tmp_path)
    for c, after in enumerate((1, 50)):
        means = np.array([m[c] for m in MCTS])
        direct = {"mean": np.mean, "iqm": lambda x: stats.trim_mean(x, 0.25)}
        for kind, func in direct.items():
            row = rows[("mcts", "greedy", after, kind)]
            assert float(row["mean"]) == pytest.approx(func(means))
            np.random.seed(7)
            _, interval = statistics.rliable_library().get_interval_estimates({"x": means[:, None]}, lambda s: np.array([func(s[:, 0])]),
                                                         reps=2000)
            low, high = interval["x"][:, 0]
            width = high - low
            assert float(row["low"]) == pytest.approx(low, abs=0.15 * width)
            assert float(row["high"]) == pytest.approx(high, abs=0.15 * width)
            assert row["seed"] == "" and float(row["confidence"]) == 0.95
    assert float(rows[("mcts", "greedy", 1, "iqm")]["mean"]) == pytest.approx(12.0)  # 11, 12, 13
    assert ("random", "greedy", 1, "mean") not in rows  # one seed: no aggregate row
    table = (tmp_path / "report.md").read_text()
    assert "| greedy | 5 | mcts | - | 1 | 5 | 17.20 [" in table and "| greedy | 5 | dqn | - | 50 | 3 | 22.00 [" in table
    assert "Learning curves: curve_greedy_5.png" in table and (tmp_path / "curve_greedy_5.png").stat().st_size > 0


def test_normalised_scores_put_random_at_0_and_plastic_at_1_and_aggregate_as_rliable_does(tmp_path):
    assert statistics.normalised(50.0, 50.0, 10.0) == 0.0 and statistics.normalised(10.0, 50.0, 10.0) == 1.0
    write_table(tmp_path, teams=("greedy", "aware"))
    write_run(tmp_path, "as_random", means=(50.0, 50.0), agent="handcoded")
    write_run(tmp_path, "as_plastic", means=(10.0, 6.0), agent="handcoded", team="aware")
    assert report([str(tmp_path)]) == 0
    table = (tmp_path / "report.md").read_text()
    assert "| handcoded | 1 | 2 | 2 | 0.50 [" in table  # 0 on greedy, 1 on aware: IQM and mean 0.5
    tasks = [np.array([(50.0 - m[0]) / 40.0 for m in MCTS])] * 2
    iqm, mean = metrics.aggregate_iqm(np.concatenate(tasks)), np.mean([t.mean() for t in tasks])
    assert f"| mcts | 1 | 2 | 10 | {iqm:.2f} [" in table and f"] | {mean:.2f} [" in table.split("| mcts | 1 | 2 | 10 |")[1]
    both = np.concatenate(tasks)  # the two tasks' means' mean: Welch's interval of weights 1/2, 1/2
    t_low, t_high = stats.t.interval(0.95, 2 * len(MCTS) - 2, loc=mean, scale=np.std(both[:5], ddof=1) / np.sqrt(10))
    assert f"| {mean:.2f} [" in table and f"| [{t_low:.2f}, {t_high:.2f}] |" in table.split("| mcts | 1 | 2 | 10 |")[1].splitlines()[0]
    estimate = statistics.aggregate(tasks, seed=0)
    assert estimate["iqm"].point == pytest.approx(iqm) and estimate["mean"].point == pytest.approx(mean)
    assert estimate["iqm"].low <= iqm <= estimate["iqm"].high
    assert (tmp_path / "aggregate_1.png").stat().st_size > 0 and (tmp_path / "aggregate_50.png").exists()
    assert (tmp_path / "profile_1.png").stat().st_size > 0 and "Performance profiles: profile_<after>.png" in table


def test_a_performance_profile_is_rliable_s_score_distribution():
    rng = np.random.default_rng(0)
    matrix = rng.normal(0.7, 0.3, size=(5, 3))  # runs x tasks
    taus = np.linspace(0.0, 1.2, 13)
    shares, intervals = statistics.score_profile([matrix[:, i] for i in range(3)], taus, seed=0, reps=500)
    expected, _ = statistics.rliable_library().create_performance_profile({"x": matrix}, taus, reps=10)
    assert shares == pytest.approx(expected["x"]) and intervals.shape == (2, len(taus))
    assert np.all(intervals[0] <= shares + 1e-12) and np.all(shares <= intervals[1] + 1e-12)
    uneven = [np.array([0.2, 0.4, 0.9]), np.array([1.1])]  # pooled: 1 run in 4 above 0.95, none above 1.1
    assert statistics.score_profile(uneven, np.array([0.1, 0.95, 1.1]), seed=0, reps=100)[0] == pytest.approx([1.0, 0.25, 0.0])


def test_a_clearly_better_agent_improves_with_probability_near_1_and_a_copy_with_one_half(tmp_path):
    better = statistics.improvement([[5.0, 6.0, 7.0]], [[30.0, 31.0, 32.0]], seed=0)
    assert better.point == 1.0 and better.low > 0.9
    assert statistics.improvement([[30.0, 31.0, 32.0]], [[5.0, 6.0, 7.0]], seed=0).point == 0.0
    copy = statistics.improvement([[5.0, 9.0, 7.0], [1.0, 2.0]], [[5.0, 9.0, 7.0], [1.0, 2.0]], seed=0)
    assert copy.point == 0.5 and copy.low < 0.5 < copy.high
    write_table(tmp_path)
    assert report([str(tmp_path), "--pairs", "dqn:mcts", "mcts:mcts"]) == 0
    table = (tmp_path / "report.md").read_text()
    # four of the five mcts seeds take fewer steps than each dqn seed, the outlier more: 12 of 15 pairs
    assert "| mcts | dqn | 50 | 1 | 0.80 [" in table and "| dqn | mcts | 50 | 1 | 0.20 [" in table
    assert "| mcts | mcts | 1 | 1 | 0.50 [" in table
    assert "| mcts | plastic_nn |" not in table  # not run: not compared
    assert (tmp_path / "improvement_50.png").exists()


def test_a_difference_of_means_has_the_bootstrap_interval_of_two_independent_sets():
    x, y = [10.0, 14.0, 9.0, 12.0, 15.0], [20.0, 18.0, 25.0, 21.0, 19.0]
    gain = statistics.difference(x, y, seed=0)
    assert gain.point == pytest.approx(np.mean(y) - np.mean(x)) and gain.n == 5
    # each set resampled on its own: about the normal interval of the two means' plug-in variances
    half = 1.96 * np.sqrt(np.var(x) / len(x) + np.var(y) / len(y))
    assert (gain.bootstrap.high - gain.bootstrap.low) / 2 == pytest.approx(half, rel=0.2)
    welch = stats.ttest_ind(y, x, equal_var=False).confidence_interval(0.95)
    assert (gain.t.low, gain.t.high) == pytest.approx((welch.low, welch.high))
    assert (gain.low, gain.high) == (min(gain.bootstrap.low, gain.t.low), max(gain.bootstrap.high, gain.t.high))
    assert statistics.difference([1.0], y, seed=0).t is None  # one run: its spread unknown, no t-interval
    assert gain.low > 0 and statistics.difference(y, x, seed=0).high < 0
    same = statistics.difference(x, x, seed=0)
    assert same.point == 0 and same.low < 0 < same.high


def test_a_cell_s_mean_has_student_s_t_interval_across_its_seeds(tmp_path):
    write_table(tmp_path)
    assert report([str(tmp_path)]) == 0
    rows = aggregate_rows(tmp_path)
    for c, after in enumerate((1, 50)):
        means = np.array([m[c] for m in MCTS])
        low, high = stats.t.interval(0.95, len(means) - 1, loc=means.mean(), scale=stats.sem(means))
        row = rows[("mcts", "greedy", after, "t")]
        assert (float(row["mean"]), float(row["low"]), float(row["high"])) == pytest.approx((means.mean(), low, high))
        assert float(row["low"]) < float(rows[("mcts", "greedy", after, "mean")]["low"])  # wider than the bootstrap's


def test_a_contrast_s_t_interval_is_welch_s():
    x, y = [10.0, 14.0, 9.0], [20.0, 18.0, 25.0, 21.0, 19.0, 30.0]
    e = statistics.t_interval([y, x], [1.0, -1.0])
    welch = stats.ttest_ind(y, x, equal_var=False).confidence_interval(0.95)
    assert (e.point, e.low, e.high, e.n) == pytest.approx((np.mean(y) - np.mean(x), welch.low, welch.high, 3))
    assert statistics.t_interval([[4.0, 4.0], [1.0, 1.0, 1.0]], [1.0, -1.0]) == statistics.Estimate(3.0, 3.0, 3.0, 2)
    with pytest.raises(ValueError, match="a set of 1 run has no spread"):
        statistics.t_interval([[4.0], x], [1.0, -1.0])


def test_a_weighted_contrast_s_t_interval_covers_its_value_95_times_in_100():
    """Three sets of three normal runs with unequal spreads, weights 1, -2, 1 (claim (b)'s
    excess): the share of intervals that hold the true contrast, 0, over 4000 draws."""
    rng = np.random.default_rng(0)
    hits = sum(e.low <= 0 <= e.high for e in (
        statistics.t_interval([list(rng.normal(0, sd, 3)) for sd in (1.0, 0.5, 2.0)], [1.0, -2.0, 1.0])
        for _ in range(4000)))
    assert 0.93 < hits / 4000 < 0.975  # the bootstrap's (statistics.contrast) about 0.84 on the same draws


def test_the_bootstrap_is_seeded_same_results_same_report(tmp_path):
    write_table(tmp_path)
    assert report([str(tmp_path), "--out", str(tmp_path / "a")]) == 0
    np.random.seed(123)  # the global stream before the report does not matter
    assert report([str(tmp_path), "--out", str(tmp_path / "b")]) == 0
    assert (tmp_path / "a" / "report.md").read_text() == (tmp_path / "b" / "report.md").read_text()
    assert (tmp_path / "a" / "report.csv").read_text() == (tmp_path / "b" / "report.csv").read_text()
    assert report([str(tmp_path), "--out", str(tmp_path / "c"), "--bootstrap-seed", "1"]) == 0
    assert (tmp_path / "a" / "report.md").read_text() != (tmp_path / "c" / "report.md").read_text()


def test_one_seed_per_cell_keeps_the_report_as_it_was(tmp_path):
    write_run(tmp_path, "mcts", agent="mcts")
    write_run(tmp_path, "random", agent="random", means=(50.0, 50.0))
    write_run(tmp_path, "plastic", agent="plastic", means=(10.0, 6.0))
    assert report([str(tmp_path)]) == 0
    table = (tmp_path / "report.md").read_text()
    assert "Across seeds" not in table and "| greedy | 5 | mcts | - | 40.0 [38.0, 42.0] (1) | 20.0 [18.0, 22.0] (1) |" in table
    with (tmp_path / "report.csv").open() as f:
        assert {r["kind"] for r in csv.DictReader(f)} == {"seed"}
    assert not [p for pattern in ("aggregate_*", "improvement_*", "curve_*") for p in tmp_path.glob(pattern)]


def final_table(report_md: str) -> list[str]:
    """The rows of the report's table after the last checkpoint (header included)."""
    section = report_md.split("### After ")[1].split("### Per cell and checkpoint")[0]
    return [line for line in section.splitlines() if line.startswith("|")]


def test_the_final_table_has_an_agent_a_row_and_a_task_a_column_with_the_across_seed_estimates(tmp_path):
    write_table(tmp_path, teams=("aware", "greedy"))
    for path in tmp_path.glob("*_aware_*/results.json"):  # aware runs on 10x10: the columns go by world, then team
        results = json.loads(path.read_text())
        path.write_text(json.dumps({**results, "world": 10}))
    for name in ("random_aware", "plastic_aware"):
        results = json.loads((tmp_path / name / "results.json").read_text())
        (tmp_path / name / "results.json").write_text(json.dumps({**results, "world": 10}))
    assert report([str(tmp_path)]) == 0
    text = (tmp_path / "report.md").read_text()
    header, rule, *rows = final_table(text)
    assert header == "| agent | greedy 5x5 | aware 10x10 |" and rule == "| --- | ---: | ---: |"
    assert [row.split(" | ")[0] for row in rows] == ["| `mcts`", "| `plastic`", "| `dqn`", "| `random`"]
    by_agent = {row.split(" | ")[0][2:]: row.split(" | ")[1:] for row in rows}
    per_cell = {(line.split(" | ")[0][2:], line.split(" | ")[2]): line.split(" | ")[6].split(" [")[0] + " " + line.split(" | ")[7]
                for line in text.split("### Per cell and checkpoint")[1].split("Learning curves")[0].splitlines()
                if " | 50 | " in line}  # the mean, then its t-interval
    assert by_agent["`mcts`"][0] == per_cell[("greedy", "mcts")]  # the same estimate as the table below
    assert by_agent["`dqn`"][0] == per_cell[("greedy", "dqn")] + " (3 seeds)"  # fewer seeds than mcts's five
    assert by_agent["`plastic`"][0] == "6.00 [4.00, 8.00]"  # one run without its steps: its own interval, no seed count
    assert by_agent["`random`"][1] == "50.00 [48.00, 52.00] |"
    assert "an agent of one seed, the 95% t-interval over its run's evaluation episodes (90% where its results file" in text


def test_a_one_run_cell_of_the_final_table_is_the_95_t_interval_over_its_episodes(tmp_path):
    """One level in one table: a run whose results keep its episodes' steps is shown with
    Student's 95% interval of their mean, not the 90% interval its results file carries."""
    write_table(tmp_path)
    steps = [3, 9, 5, 7, 6, 4, 8, 6, 5, 7]  # mean 6, plastic's after 50
    for name, shift in (("plastic_greedy", 0), ("random_greedy", 44)):  # random's mean 50
        path = tmp_path / name / "results.json"
        results = json.loads(path.read_text())
        for evaluation in results["evaluations"]:
            evaluation["steps"] = [s + shift for s in steps]
        path.write_text(json.dumps(results))
    assert report([str(tmp_path)]) == 0
    text = (tmp_path / "report.md").read_text()
    rows = {row.split(" | ")[0][2:]: row.split(" | ")[1] for row in final_table(text)[2:]}
    half = stats.t.ppf(0.975, len(steps) - 1) * np.std(steps, ddof=1) / np.sqrt(len(steps))
    assert rows["`plastic`"] == f"6.00 [{6 - half:.2f}, {6 + half:.2f}] |"
    assert "over its run's evaluation episodes." in text and "where its results file" not in text


def test_a_cell_s_interval_stays_where_it_is_when_other_runs_join_the_table(tmp_path):
    write_table(tmp_path / "before")
    write_table(tmp_path / "after", teams=("greedy", "aware"))
    for seed, means in enumerate([(20.0, 10.0), (21.0, 11.0), (23.0, 9.0), (22.0, 12.0), (25.0, 10.0)]):
        write_run(tmp_path / "after", f"plastic_nn_{seed}", seed=seed, means=means, agent="plastic_nn")
    for table in ("before", "after"):
        assert report([str(tmp_path / table)]) == 0
    before, after = (aggregate_rows(tmp_path / table) for table in ("before", "after"))
    for key in [k for k in before if k[1] == "greedy" and k[0] in ("mcts", "dqn")]:
        assert (before[key]["low"], before[key]["high"]) == (after[key]["low"], after[key]["high"])


def test_the_iqm_is_scipy_s_trimmed_mean_to_the_last_bit():
    rng = np.random.default_rng(0)
    for shape in ((5,), (4, 3), (7, 2), (10, 1), (2, 5)):
        scores = rng.normal(size=shape).round(1)  # ties as well
        assert np.array_equal(statistics.iqm(scores, axis=0), stats.trim_mean(scores, 0.25, axis=0))
        assert statistics.iqm(scores, axis=None) == metrics.aggregate_iqm(scores)


def test_the_pair_share_is_rliable_s_probability_of_improvement():
    rng = np.random.default_rng(1)
    for n, m in ((5, 5), (3, 5), (1, 4)):
        x, y = rng.integers(0, 4, size=n).astype(float), rng.integers(0, 4, size=m).astype(float)  # many ties
        assert statistics.pair_share(x, y) == pytest.approx(metrics.probability_of_improvement(x[:, None], y[:, None]))
    same = np.array([1.0, 2.0, 3.0])
    assert statistics.pair_share(same, same) == 0.5


@pytest.mark.slow
def test_the_published_report_is_what_its_runs_give(tmp_path):
    published = Path(__file__).parent.parent / "results" / "thesis-table-seeds"
    assert report([str(published / "runs"), "--out", str(tmp_path), "--reps", "2000"]) == 0
    assert (tmp_path / "report.md").read_text() == (published / "report.md").read_text()


def test_the_readme_s_table_across_seeds_is_the_published_report_s():
    root = Path(__file__).parent.parent
    published = final_table((root / "results" / "thesis-table-seeds" / "report.md").read_text())
    readme = root.joinpath("README.md").read_text().splitlines()
    start = readme.index(published[0])
    assert readme[start:start + len(published)] == published


@pytest.mark.parametrize("args, message", [
    (["--pairs", "mcts"], "--pairs mcts is invalid: must be X:Y, two agent names"),
    (["--reps", "0"], "--reps 0 is invalid: must be an integer >= 1"),
    (["--bootstrap-seed", "-1"], "--bootstrap-seed -1 is invalid: must be an integer >= 0"),
])
def test_a_bad_statistics_option_is_refused_in_one_line(args, message, tmp_path, capsys):
    write_table(tmp_path)
    assert report([str(tmp_path), "--out", str(tmp_path / "out"), *args]) == 2
    err = capsys.readouterr().err
    assert err.strip() == f"error: {message}" and not (tmp_path / "out").exists()
