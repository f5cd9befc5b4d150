"""The training command: its refusals called in-process (``cli.train``), and runs through the
real entry point (``python train.py``), one process per call."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from adhoc_torchrl.testing.command_line import refused_in_one_line, train

ROOT = Path(__file__).resolve().parents[1]


def train_process(*args, cwd, run="run") -> subprocess.CompletedProcess:
    """``python train.py`` in a process of its own, as a user runs it."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [sys.executable, str(ROOT / "train.py"), *args, f"hydra.run.dir={cwd}/{run}", f"hydra.sweep.dir={cwd}/sweep"],
        cwd=cwd, env=env, capture_output=True, text=True, timeout=300,
    )


@pytest.mark.parametrize(
    "arg, message",
    [
        ("world=2", "world=2 is not available: choose one of 5, 10, 20 (or world.size=N for any N in [3, 50])"),
        ("team=nope", "team=nope is not available: choose one of aware, greedy"),
        ("agent=nope", "agent=nope is not available: choose one of dqn, handcoded, mcts, mcts_library, mcts_plus, mcts_true_team, plastic, plastic_nn, random"),
        ("eval.episodes=-5", "eval.episodes=-5 is invalid: must be an integer >= 1"),
        ("eval.episodes=abc", "eval.episodes='abc' is invalid: must be an integer >= 1"),
        ("world.size=2", "world.size=2 is invalid: must be an integer in [3, 50]"),
        ("world.size=51", "world.size=51 is invalid: must be an integer in [3, 50]"),
        ("planner.playouts=-5", "planner.playouts=-5 is invalid: must be an integer >= 1"),
        ("planner.c=-1", "planner.c=-1.0 is invalid: must be a finite number >= 0"),
        ("planner.c=inf", "planner.c=inf is invalid: must be a finite number >= 0"),
        ("learner.lr=nan", "learner.lr=nan is invalid: must be a finite number > 0"),
        ("train.epsilon=-inf", "train.epsilon=-inf is invalid: must be a finite number in [0, 1]"),
        ("+planner.foo=1", "planner.foo is not a setting"),
        ("+foo=1", "foo is not a setting"),
        ("+team.pathh=shortest", "team.pathh is not a setting: did you mean team.path?"),
        ("train.evaluate_after=[50,1]", "train.evaluate_after=[50, 1] is invalid: must be a non-empty, strictly increasing list"),
        ("train.evaluate_after=[1,1]", "train.evaluate_after=[1, 1] is invalid: must be a non-empty, strictly increasing list"),
        ("train.evaluate_after=[]", "train.evaluate_after=[] is invalid: must be a non-empty, strictly increasing list"),
        ("~planner", "planner cannot be removed"),
        ("planner.c=[", "planner.c=[ cannot be read"),
        ("agent=dqn agent.batch_size=2.5", "agent.batch_size=2.5 is invalid: must be an integer >= 1"),
    ],
)
def test_bad_input_is_one_clear_line_and_writes_nothing(arg, message, tmp_path):
    refused_in_one_line(train(*arg.split(), cwd=tmp_path), message, tmp_path)


def test_through_the_real_entry_point_a_refusal_is_one_line_before_torch_loads(tmp_path):
    code = ("import runpy, sys; sys.argv = ['train.py', 'world.size=51']\n"
            "try: runpy.run_path(sys.argv[0], run_name='__main__')\n"
            "except SystemExit as exit: print('torch' in sys.modules, exit.code)")
    result = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300,
                            env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert result.stdout.split() == ["False", "1"], result.stdout + result.stderr
    assert result.stderr.strip() == "error: world.size=51 is invalid: must be an integer in [3, 50]"
    real = train_process("world.size=51", cwd=tmp_path)
    assert real.returncode == 1 and real.stderr.strip() == result.stderr.strip() and not list(tmp_path.iterdir())


def test_a_world_larger_than_the_largest_is_refused_before_anything_is_allocated():
    from adhoc_torchrl.envs.options import MAX_SIZE
    from adhoc_torchrl.envs.pursuit_env import PursuitEnv

    with pytest.raises(ValueError, match=f"world size {MAX_SIZE + 1} is invalid: must be an integer >= 3 and <= {MAX_SIZE}"):
        PursuitEnv(size=MAX_SIZE + 1)


@pytest.mark.slow
def test_run_writes_results_config_and_events(tmp_path):
    result = train_process("agent=handcoded", "team=aware", "world=5", "eval.episodes=20", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    run = tmp_path / "run"
    results = json.loads((run / "results.json").read_text())
    evaluation = results["evaluations"][0]
    assert evaluation["episodes"] == 20 and len(evaluation["steps"]) == 20
    assert evaluation["low"] <= evaluation["mean"] <= evaluation["high"]
    assert (run / ".hydra" / "config.yaml").exists()
    assert list((run / "tensorboard").glob("events.out.tfevents.*"))
    assert "steps to capture" in result.stdout


@pytest.mark.slow
def test_same_seed_same_numbers_other_seed_same_starts(tmp_path):
    def steps(seed, name):
        out = train_process("eval.episodes=30", f"seed={seed}", cwd=tmp_path, run=name)
        assert out.returncode == 0, out.stderr
        results = json.loads((tmp_path / name / "results.json").read_text())
        return results["evaluations"][0]["steps"], results["start_states_sha1"]

    a, b, c = steps(0, "a"), steps(0, "b"), steps(1, "c")
    assert a == b
    assert a[1] == c[1] and a[0] != c[0]


@pytest.mark.slow
def test_multirun_sweeps_groups(tmp_path):
    result = train_process("-m", "team=greedy,aware", "world=5", "eval.episodes=10", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    jobs = sorted(p.name for p in (tmp_path / "sweep").iterdir() if p.is_dir())
    assert jobs == ["0_handcoded_greedy_5", "1_handcoded_aware_5"]
    assert all((tmp_path / "sweep" / job / "results.json").exists() for job in jobs)


@pytest.mark.slow
def test_parallel_launcher_sweep_and_its_report(tmp_path):
    result = train_process("-m", "hydra/launcher=parallel", "agent=handcoded,random", "world=5", "eval.episodes=8",
                           "train.evaluate_after=[1,5]", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    sweep = tmp_path / "sweep"
    assert sorted(p.name for p in sweep.iterdir() if p.is_dir()) == ["0_handcoded_greedy_5", "1_random_greedy_5"]
    from adhoc_torchrl.experiment.report import main as report

    assert report([str(sweep), "--out", str(tmp_path / "report")]) == 0
    rows = (tmp_path / "report" / "report.csv").read_text().strip().splitlines()
    assert rows[0].startswith("agent,team,world,variant,seed,after_episodes,mean") and len(rows) == 1 + 2 * 2
    table = (tmp_path / "report" / "report.md").read_text()
    assert "| greedy | 5 | handcoded |" in table and "| greedy | 5 | random |" in table
    chart = tmp_path / "report" / "chart_greedy_5.png"
    assert chart.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_report_on_a_directory_without_results_is_one_line(tmp_path, capsys):
    from adhoc_torchrl.experiment.report import main as report

    assert report([str(tmp_path)]) == 2
    assert capsys.readouterr().err.strip() == f"error: no results.json under {tmp_path}"
