"""The claims' tests on tables written by hand, where each verdict is known."""
from __future__ import annotations

import json

import pytest

from adhoc_torchrl.experiment import claims
from adhoc_torchrl.experiment.report import collect

PLASTIC_STEPS = [18, 22] * 50  # mean 20, the margin of (a) 2 steps
# (team, agent) -> {checkpoint: each seed's mean}
LEARNERS = {
    ("greedy", "mcts"): {50: [40.0, 41.0, 42.0], 200: [26.9, 27.0, 27.1]},  # 7 steps behind plastic
    ("greedy", "mcts_true_team"): {200: [20.9, 21.0, 21.1]},  # teammates cost 6, the world 1
    ("greedy", "plastic_nn"): {200: [25.9, 26.0, 26.1]},
    ("greedy", "dqn"): {200: [50.0, 51.0, 52.0]},  # after 200 still behind mcts after 50
    ("aware", "mcts"): {50: [35.0, 36.0, 37.0], 200: [19.9, 20.0, 20.1]},  # level with plastic
    ("aware", "mcts_true_team"): {200: [19.0, 20.0, 21.0]},  # nothing to tell the models apart
    ("aware", "plastic_nn"): {200: [19.0, 20.0, 21.0]},
    ("aware", "dqn"): {200: [30.0, 31.0, 32.0]},  # ahead of mcts after 50
    ("greedy", "mcts_plus"): {50: [24.0, 25.0, 26.0], 200: [19.9, 20.0, 20.1]},  # ahead of mcts, level with plastic
    ("aware", "mcts_plus"): {50: [29.9, 30.0, 30.1], 200: [24.9, 25.0, 25.1]},  # behind both
}


def write(root, name, agent, team, evaluations, seed=0, learns=True, schedule=()):
    run = root / name
    run.mkdir(parents=True)
    rows = [{"after_episodes": after, "team": team.split("_then_")[-1] if after > 100 else team.split("_then_")[0],
             "mean": mean, "low": mean - 1, "high": mean + 1, "capped": 0, "episodes": len(steps) or 100,
             "confidence": 0.9, "steps": steps} for after, mean, steps in evaluations]
    results = {"agent": agent, "team": team, "world": 5, "seed": seed, "learns": learns, "evaluations": rows,
               "config": {"seed": seed, "agent": {"name": agent}, "train": {"team_schedule": [list(s) for s in schedule]}}}
    (run / "results.json").write_text(json.dumps(results))


@pytest.fixture
def table(tmp_path):
    root = tmp_path / "table"
    for team in ("greedy", "aware"):
        write(root, f"plastic_{team}", "plastic", team, [(200, 20.0, PLASTIC_STEPS)], learns=False)
    for (team, agent), checkpoints in LEARNERS.items():
        for seed in range(3):
            write(root, f"{agent}_{team}_seed{seed}", agent, team,
                  [(after, means[seed], []) for after, means in checkpoints.items()], seed=seed)
    return root


@pytest.fixture
def switch(tmp_path):
    """Three seeds of mcts and dqn switched from greedy to aware after 100, and fresh with aware:
    mcts's switched runs 20 steps ahead of its fresh ones one episode in, dqn's one behind."""
    root = tmp_path / "switch"
    for seed in range(3):
        for agent, switched, fresh in (("mcts", 10.0, 30.0), ("dqn", 51.0, 50.0)):
            write(root, f"{agent}_switched_{seed}", agent, "greedy_then_aware", [(101, switched + seed, [])], seed=seed,
                  schedule=(("greedy", 100), ("aware", 10)))
            write(root, f"{agent}_fresh_{seed}", agent, "aware", [(1, fresh + seed, [])], seed=seed)
    return root


def test_a_learning_agent_is_sampled_by_its_seeds_and_one_that_learns_nothing_by_its_episodes(table, tmp_path):
    data = claims.samples(collect(table))
    assert data[("mcts", "greedy", 5, 200)] == [26.9, 27.0, 27.1]
    assert data[("plastic", "greedy", 5, 200)] == [float(s) for s in PLASTIC_STEPS]
    write(tmp_path / "one", "mcts_0", "mcts", "greedy", [(200, 27.0, [20] * 100)])
    assert claims.samples(collect(tmp_path / "one")) == {}  # one training run: no interval across runs


def test_each_claim_holds_fails_or_is_not_shown_where_its_intervals_say(table, switch):
    data = claims.samples(collect(table))
    verdict_a, rows_a, *_ = claims.claim_a(data, seed=0, reps=500)
    assert [r.split(" | ")[6] for r in rows_a[2:]] == ["held", "not held"]  # aware first, then greedy
    d = claims.contrast_with_t([LEARNERS[("greedy", "mcts")][200], [float(s) for s in PLASTIC_STEPS]], [1, -1], 0, 500)
    assert rows_a[3].endswith(f"| {max(abs(d.low), abs(d.high)) / 20:.0%} |")  # 7 steps behind: about 35% of plastic's 20
    assert verdict_a == "not shown as a whole: held in 1, not held in 1 of 2 cells"
    verdict_b, rows_b, *_ = claims.claim_b(data, seed=0, reps=500)
    assert [r.rsplit("|", 2)[-2].strip() for r in rows_b[2:]] == ["not shown", "held"]
    assert "| greedy | 5 | +6.00 [" in rows_b[3]  # mcts - mcts_true_team
    verdict_c, rows_c, *_ = claims.claim_c(data, seed=0, reps=500)
    assert [r.rsplit("|", 2)[-2].strip() for r in rows_c[2:]] == ["not held", "held"]
    assert "| +10.00 [" in rows_c[3]
    runs = [claims.switch_report.load_run(p) for p in sorted(switch.rglob("results.json"))]
    verdict_d, rows_d, *_ = claims.claim_d(runs, seed=0, reps=500)
    assert verdict_d == "held at the first shared k"
    assert "| 5 | to aware after 100 | 1 | +20.00 [" in rows_d[2] and "| -1.00 [" in rows_d[2] and "| +21.00 [" in rows_d[2]
    for run in runs:  # dqn's switched runs now far ahead of its fresh ones: it reuses more than mcts
        if run["agent"] == "dqn" and run["switches"]:
            run["evaluations"][0]["mean"] -= 45.0
    assert claims.claim_d(runs, seed=0, reps=500)[0] == "not held at the first shared k"


def test_the_goals_are_met_or_not_where_their_intervals_say(table):
    data = claims.samples(collect(table))
    verdict_e, rows_e, *_ = claims.goal_e(data, seed=0, reps=500)
    assert [r.rsplit("|", 2)[-2].strip() for r in rows_e[2:]] == ["not met", "met"]  # aware first, then greedy
    assert verdict_e == "met in 1, not met in 1 of 2 cells"
    assert "| +5.00 [" in rows_e[2] and "| +0.00 [" in rows_e[3]
    verdict_f, rows_f, *_ = claims.goal_f(data, seed=0, reps=500)
    assert [r.rsplit("|", 2)[-2].strip() for r in rows_f[2:]] == ["not met", "met"]
    assert "| +10.00 [" in rows_f[2] and "| -2.00 [" in rows_f[3]
    verdict_g, rows_g, *_ = claims.goal_g(data, seed=0, reps=500)
    assert [r.rsplit("|", 2)[-2].strip() for r in rows_g[2:]] == ["not met", "met"]
    assert "| +5.00 [" in rows_g[2] and "| -7.00 [" in rows_g[3]
    # level is met too: the goal is "within noise", not "ahead"; ahead of mcts is not shown where level
    data[("mcts_plus", "aware", 5, 200)] = data[("plastic", "aware", 5, 200)][:3]
    assert claims.goal_e(data, seed=0, reps=500)[0] == "met in all 2 cells"
    data[("mcts_plus", "aware", 5, 200)] = [19.0, 20.0, 21.0]
    assert claims.goal_g(data, seed=0, reps=500)[0] == "not shown as a whole: met in 1, not shown in 1 of 2 cells"


def test_a_verdict_needs_the_t_interval_to_separate_too(table):
    """Three seeds each whose ranges do not meet: every bootstrap resample of the difference
    lies below 0, but with three seeds the t-interval holds 0, so the verdict is not shown."""
    data = claims.samples(collect(table))
    data[("mcts_plus", "greedy", 5, 200)], data[("mcts", "greedy", 5, 200)] = [16.0, 20.0, 24.0], [24.5, 28.5, 32.5]
    d = claims.contrast_with_t([data[("mcts_plus", "greedy", 5, 200)], data[("mcts", "greedy", 5, 200)]], [1.0, -1.0], 0, 500)
    assert d.bootstrap.high < 0 < d.t.high and (d.low, d.high) == (d.t.low, d.t.high)
    rows = claims.goal_g(data, seed=0, reps=500)[1]
    assert rows[3].startswith("| greedy | 5 |") and rows[3].endswith("| not shown |")
    assert f"| {d} |" in rows[3] and " t [" in str(d)


def test_each_verdict_is_decided_again_at_bonferroni_s_level_over_the_page_s_contrasts(table):
    """Three seeds each, 4 steps apart: both 95% intervals lie below 0, but at 1 - 0.05/16
    Welch's t-interval (4 degrees of freedom) is wide enough to hold 0."""
    from scipy import stats

    data = claims.samples(collect(table))
    ours, theirs = [20.0, 21.0, 22.0], [24.0, 25.0, 26.0]
    data[("mcts_plus", "greedy", 5, 200)], data[("mcts", "greedy", 5, 200)] = ours, theirs
    answer = claims.goal_g(data, seed=0, reps=500)
    assert answer.lines[3].startswith("| greedy | 5 |") and answer.lines[3].endswith("| met |")
    decision = answer.decisions[1]
    assert decision.verdict(claims.family_measure(1)) == "met" and decision.verdict(claims.family_measure(16)) == "not shown"
    interval = claims.family_measure(16)([ours, theirs], [1.0, -1.0])
    assert interval.point == pytest.approx(-4.0)
    assert interval.high - interval.point == pytest.approx(stats.t.ppf(1 - 0.05 / 32, 4) * (2 / 3) ** 0.5)
    assert answer.combine([decision.verdict(claims.family_measure(16)), "not met"]) == (
        "not shown as a whole: not met in 1, not shown in 1 of 2 cells")


def test_the_page_counts_its_contrasts_and_gives_each_verdict_at_the_family_level(table, switch):
    assert claims.main([str(table), "--switch", str(switch), "--out", str(table / "out")]) == 0
    text = (table / "out" / "claims.md").read_text()
    # two cells: (a), (c), (e), (f), (g) one contrast each, (b) two; (d) its first k's two
    assert "The page's verdicts read 16 contrasts" in text and "t-intervals at 99.688% (Bonferroni over the 16)" in text
    assert "| (g) mcts_plus ahead of mcts | after 200 episodes, the interval of mcts_plus - mcts lies below 0 | " \
           "met in 1, not met in 1 of 2 cells | met in 1, not met in 1 of 2 cells |" in text
    section = text.split("## (b)")[1].split("\n## ")[0]
    assert "| verdict | at the family level |" in section and "| not shown | not shown |" in section


def test_a_claim_over_its_cells():
    assert claims.overall(["held", "held"]) == "held in all 2 cells"
    assert claims.overall(["not held"] * 3) == "not held in all 3 cells"
    assert claims.overall(["not shown", "not shown"]) == "not shown as a whole: not shown in 2 of 2 cells"
    assert claims.overall([]).startswith("not shown")


def test_the_command_writes_every_claim(table, switch, capsys):
    assert claims.main([str(table), "--switch", str(switch), "--out", str(table / "out")]) == 0
    text = (table / "out" / "claims.md").read_text()
    assert text.count("\n## ") == 7 and "| (g) mcts_plus ahead of mcts" in text and "| (d) the modelled task is reused" in text and "| (f) mcts_plus learns" in text
    assert claims.main([str(table), "--out", str(table / "alone")]) == 0  # no switch runs: (d) says so
    assert "No cell has every run this test needs." in (table / "alone" / "claims.md").read_text()


def test_a_missing_directory_is_one_line(tmp_path, capsys):
    assert claims.main([str(tmp_path / "nowhere")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "nowhere is not a directory" in err
