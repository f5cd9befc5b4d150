"""The report over a directory of runs: grouped by config, seeds aggregated, bad files skipped."""
import copy
import json

from adhoc_torchrl.experiment.report import main as report

CONFIG = {"seed": 0, "threads": 1, "world": {"size": 5, "prey_can_stay": True}, "planner": {"playouts": 1000},
          "logger": {"tensorboard": True}}


def write_run(root, name, seed=0, means=(40.0, 20.0), episodes=20, agent="dqn", team="greedy", **changes):
    """A results.json as a run writes it; ``changes`` maps dotted config keys to values."""
    config = copy.deepcopy(CONFIG)
    config["seed"] = seed
    for dotted, value in changes.items():
        section, key = dotted.split(".")
        config.setdefault(section, {})[key] = value
    evaluations = [
        {"after_episodes": after, "mean": mean, "low": mean - 2, "high": mean + 2, "capped": 1, "episodes": episodes,
         "confidence": 0.9}
        for after, mean in zip((1, 50), means)
    ]
    run = root / name
    run.mkdir(parents=True)
    results = {"agent": agent, "team": team, "world": 5, "seed": seed, "config": config, "evaluations": evaluations}
    (run / "results.json").write_text(json.dumps(results))


def test_seeds_of_one_config_are_aggregated_and_kept_apart_in_the_csv(tmp_path):
    write_run(tmp_path, "0", seed=0, means=(40.0, 20.0))
    write_run(tmp_path, "1", seed=1, means=(44.0, 24.0))
    assert report([str(tmp_path)]) == 0
    rows = (tmp_path / "report.csv").read_text().splitlines()
    assert rows[0].split(",")[:6] == ["agent", "team", "world", "variant", "seed", "after_episodes"]
    assert rows[0].split(",")[-1] == "kind"
    seeds = [r.split(",")[4] for r in rows[1:] if r.endswith(",seed")]
    assert sorted(seeds) == ["0", "0", "1", "1"]  # a row per seed and checkpoint
    assert sorted(r.rsplit(",", 1)[1] for r in rows[1:] if not r.endswith(",seed")) == ["iqm", "iqm", "mean", "mean", "t", "t"]
    table = (tmp_path / "report.md").read_text().split("## Across seeds")[0]  # the thesis's table
    body = [line for line in table.splitlines() if line.startswith("| greedy")]
    assert len(body) == 1  # one experiment: one row
    # mean over seeds of the means, standard deviation across seeds (sqrt(8) = 2.8), the seed count
    assert "42.0 ± 2.8 (n = 2 seeds, 2 capped)" in body[0] and "22.0 ± 2.8 (n = 2 seeds" in body[0]


def test_runs_that_differ_in_a_setting_are_separate_rows_named_by_it(tmp_path):
    write_run(tmp_path, "a", means=(40.0, 20.0))
    write_run(tmp_path, "b", means=(30.0, 10.0), **{"world.prey_can_stay": False})
    write_run(tmp_path, "c", seed=5, means=(41.0, 21.0), **{"logger.tensorboard": False})  # same experiment as "a"
    assert report([str(tmp_path)]) == 0
    table = (tmp_path / "report.md").read_text().split("## Across seeds")[0]
    body = [line for line in table.splitlines() if line.startswith("| greedy")]
    assert len(body) == 2
    assert any("world.prey_can_stay=False" in line and "30.0 [28.0, 32.0]" in line for line in body)
    assert any("world.prey_can_stay=True" in line and "n = 2 seeds" in line for line in body)
    csv_text = (tmp_path / "report.csv").read_bytes()
    assert b"\r" not in csv_text and b"world.prey_can_stay=False" in csv_text


def test_an_unreadable_results_file_is_skipped_with_one_warning(tmp_path, capsys):
    write_run(tmp_path, "good")
    (tmp_path / "binary").mkdir()
    (tmp_path / "binary" / "results.json").write_bytes(b"\xff\xfe\x00")
    (tmp_path / "text").mkdir()
    (tmp_path / "text" / "results.json").write_text(json.dumps({"agent": "x", "team": "greedy", "world": 5, "evaluations": [
        {"after_episodes": 1, "mean": "x", "low": 1, "high": 2, "capped": 0, "episodes": 3}]}))
    assert report([str(tmp_path)]) == 0
    warnings = capsys.readouterr().err.strip().splitlines()
    assert len(warnings) == 2 and all(w.startswith("warning: skipped ") for w in warnings)
    assert any("binary" in w for w in warnings) and any("text" in w for w in warnings)
    assert "| greedy | 5 | dqn |" in (tmp_path / "report.md").read_text()


def test_one_episode_has_no_interval(tmp_path):
    write_run(tmp_path, "one", episodes=1)
    assert report([str(tmp_path)]) == 0
    assert "40.0 (one episode: no interval; 1 capped)" in (tmp_path / "report.md").read_text()


def test_every_agent_has_its_place_and_a_colour_of_its_own():
    from adhoc_torchrl.agents.registry import AGENTS
    from adhoc_torchrl.experiment.report import AGENT_ORDER, COLOURS

    assert sorted(AGENT_ORDER) == sorted(AGENTS)
    assert set(COLOURS) == set(AGENT_ORDER) and len(set(COLOURS.values())) == len(COLOURS)


def test_a_run_from_before_a_setting_existed_counts_as_its_default(tmp_path):
    write_run(tmp_path, "old", seed=0, means=(40.0, 20.0))  # no learner.lr_decay: it ran before the setting
    write_run(tmp_path, "new", seed=1, means=(44.0, 24.0), **{"learner.lr_decay": 0})  # the default, spelt out
    write_run(tmp_path, "other", seed=2, means=(30.0, 10.0), **{"learner.lr_decay": 50})
    assert report([str(tmp_path)]) == 0
    body = [line for line in (tmp_path / "report.md").read_text().split("## Across seeds")[0].splitlines()
            if line.startswith("| greedy")]
    assert len(body) == 2
    assert any("learner.lr_decay=0" in line and "42.0 ± 2.8 (n = 2 seeds" in line for line in body)
    assert any("learner.lr_decay=50" in line and "30.0 [28.0, 32.0]" in line for line in body)
