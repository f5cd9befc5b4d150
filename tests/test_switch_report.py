"""The switch report's recoveries and world-model windows, on runs written by hand."""
from __future__ import annotations

import json

import pytest
from torch.utils.tensorboard import SummaryWriter

from adhoc_torchrl.experiment.switch_report import load_run, main, reuse_rows, switch_rows, verdict


def write_run(path, agent, team, schedule, evaluations, scalars, seed=None):
    path.mkdir(parents=True)
    rows = [{"after_episodes": a, "team": t, "mean": m, "low": m - 1, "high": m + 1} for a, t, m in evaluations]
    results = {"agent": agent, "team": team, "world": 5, "evaluations": rows,
               "config": {"train": {"team_schedule": schedule}}, **({} if seed is None else {"seed": seed})}
    (path / "results.json").write_text(json.dumps(results))
    writer = SummaryWriter(str(path / "tensorboard"))
    for tag, series in scalars.items():
        for step, value in series.items():
            writer.add_scalar(tag, value, step)
    writer.close()


@pytest.fixture
def runs(tmp_path):
    schedule = [["greedy", 20], ["aware", 20], ["greedy", 10]]
    world = {step: (0.8 if step <= 20 else 0.6) for step in range(1, 51)}
    write_run(tmp_path / "switched", "mcts_library", "greedy_then_aware_then_greedy", schedule,
              [(20, "greedy", 10.0), (25, "aware", 9.0), (30, "aware", 7.5), (40, "aware", 7.0), (45, "greedy", 12.0),
               (50, "greedy", 10.5)],
              {"heldout/world/predator_exact": world, "library/spawned": {22: 1.0, 44: 0.0},
               "library/current": {s: float(22 < s <= 41) for s in range(1, 51)},
               "library/belief_0": {s: 0.99 if s <= 22 else 0.01 if s <= 40 else 0.5 if s == 41 else 0.95
                                    for s in range(1, 51)}})
    write_run(tmp_path / "fresh", "mcts", "aware", [], [(5, "aware", 12.0), (10, "aware", 8.0), (20, "aware", 7.0)], {})
    return tmp_path


def test_recovery_is_counted_to_the_right_reference(runs):
    rows = {(r["run"], r["switch"]): r for r in switch_rows([load_run(p) for p in sorted(runs.rglob("results.json"))])}
    fresh = rows[("fresh", "fresh with aware")]
    assert fresh["reference"] == 8.0 and fresh["recovery"] == 10  # under its own final top (7 + 1) at episode 10
    to_aware = rows[("switched", "to aware after 20")]
    assert to_aware["reference"] == 8.0 and to_aware["recovery"] == 10  # a new team: the fresh agent's level
    back = rows[("switched", "to greedy after 40")]
    assert back["reference"] == 11.0 and back["recovery"] == 10  # a team met before: its own level then (10 + 1)
    assert to_aware["world_before"] == pytest.approx(0.8) and to_aware["world_after"] == pytest.approx(0.6)
    assert to_aware["spawns"] == 1 and back["spawns"] == 0
    assert back["recognised"] == 2 and to_aware["recognised"] is None  # greedy's model, above 0.9 at episode 42


def test_the_command_writes_the_table_and_the_figure(runs, capsys):
    assert main([str(runs), "--out", str(runs / "out")]) == 0
    table = (runs / "out" / "switch.md").read_text()
    assert "| switched | mcts_library | to aware after 20 | 8.00 | 10 |" in table
    assert (runs / "out" / "switch.png").stat().st_size > 10_000


def test_runs_without_a_switch_are_one_line(tmp_path, capsys):
    write_run(tmp_path / "fresh", "mcts", "aware", [], [(5, "aware", 12.0)], {})
    assert main([str(tmp_path)]) == 2
    assert capsys.readouterr().err.strip().count("\n") == 0


@pytest.fixture
def seeds(tmp_path):
    """Three seeds of mcts and dqn, switched from greedy to aware after 20 and fresh with aware:
    mcts's switched runs ahead one episode in, level with the fresh ones five in; dqn's behind."""
    schedule, out = [["greedy", 20], ["aware", 10]], tmp_path / "seeds"
    for seed, shift in enumerate((0.0, 1.0, 2.0)):
        write_run(out / f"mcts_switched_{seed}", "mcts", "greedy_then_aware", schedule,
                  [(20, "greedy", 40.0 + shift), (21, "aware", 10.0 + shift), (25, "aware", 10.0 + shift)], {}, seed)
        write_run(out / f"mcts_fresh_{seed}", "mcts", "aware", [],
                  [(1, "aware", 30.0 + shift), (5, "aware", (9.0, 12.0, 11.0)[seed]), (10, "aware", 8.0)], {}, seed)
        write_run(out / f"dqn_switched_{seed}", "dqn", "greedy_then_aware", schedule,
                  [(21, "aware", 50.0 + shift)], {}, seed)
        write_run(out / f"dqn_fresh_{seed}", "dqn", "aware", [], [(1, "aware", 40.0 + shift)], {}, seed)
    return out


def test_reuse_compares_each_agent_s_switched_seeds_with_its_fresh_ones(seeds):
    rows = {(r["agent"], r["k"]): r for r in reuse_rows([load_run(p) for p in sorted(seeds.rglob("results.json"))])}
    assert set(rows) == {("mcts", 1), ("mcts", 5), ("dqn", 1)}  # k = 10: no switched checkpoint at 30
    one_in = rows[("mcts", 1)]
    assert one_in["switched"].point == 11.0 and one_in["fresh"].point == 31.0 and one_in["gain"].point == 20.0
    assert one_in["switched"].n == 3 and one_in["switched"].low < 11.0 < one_in["switched"].high
    assert verdict(one_in["gain"]) == "fewer steps after the switch"
    assert verdict(rows[("mcts", 5)]["gain"]) == "within noise"  # 11 against 10.67, seeds spread over 3
    assert rows[("dqn", 1)]["gain"].point == -10.0  # its own fresh runs, not mcts's
    assert verdict(rows[("dqn", 1)]["gain"]) == "more steps after the switch"


def test_one_seed_is_not_a_verdict(seeds):
    rows = reuse_rows([load_run(p) for p in sorted(seeds.glob("mcts_*_0/results.json"))])
    assert [r["k"] for r in rows] == [1, 5] and all(verdict(r["gain"]) == "one seed: not shown" for r in rows)


def test_the_command_adds_the_reuse_section_and_figure_where_seeds_ran(seeds, capsys):
    assert main([str(seeds), "--out", str(seeds / "out")]) == 0
    table = (seeds / "out" / "switch.md").read_text()
    assert "## Reuse across seeds" in table and "| mcts | 5 | to aware after 20 | 1 | 11.00 [" in table
    assert (seeds / "out" / "reuse.png").stat().st_size > 10_000
    one = seeds / "one"
    assert main([str(seeds / "mcts_switched_0"), str(seeds / "mcts_fresh_0"), "--out", str(one)]) == 0  # no section
    assert "Reuse" not in (one / "switch.md").read_text() and not (one / "reuse.png").exists()
