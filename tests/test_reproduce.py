"""The one-command table (adhoc_torchrl/reproduce.py): it runs, reports, and continues
where an interrupted session left it."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
QUICK = ["--agents", "mcts", "handcoded", "random", "--sizes", "5", "--teams", "greedy", "--jobs", "1",
         "--every", "1", "eval.episodes=4", "planner.playouts=16", "world.max_steps=30", "train.evaluate_after=[1,3]",
         "logger.tensorboard=false"]


def reproduce(tmp_path: Path, *args: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen([sys.executable, "-m", "adhoc_torchrl.reproduce", "--runs", "runs", "--out", "out", *args],
                            cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_an_interrupted_table_continues_and_is_published(tmp_path):
    first = reproduce(tmp_path, *QUICK)
    progress = tmp_path / "runs" / "0_mcts_greedy_5" / "progress.json"
    deadline = time.monotonic() + 120
    while not progress.exists() and time.monotonic() < deadline:  # the first job has a checkpoint
        time.sleep(0.1)
    first.send_signal(signal.SIGTERM)
    out, err = first.communicate(timeout=180)
    assert first.returncode == 143, err
    assert "interrupted: run the same command again to continue" in err
    assert not (tmp_path / "out").exists()
    episode = json.loads(progress.read_text())["episode"]
    assert episode < 3  # stopped part-way

    second = reproduce(tmp_path, *QUICK)
    out, err = second.communicate(timeout=300)
    assert second.returncode == 0, err
    assert "3/3 jobs complete" in out and "done: mcts greedy 5:" in out
    log = (tmp_path / "runs" / "sweep.log").read_text()
    assert "resuming" in log.lower() or log.count("run directory: ") >= 4  # the mcts job ran twice, resumed

    published = tmp_path / "out"
    assert {"report.md", "report.csv", "table.json", "chart_greedy_5.png"} <= {p.name for p in published.iterdir()}
    runs = sorted(p.name for p in (published / "runs").iterdir())
    assert runs == ["0_mcts_greedy_5", "1_handcoded_greedy_5", "2_random_greedy_5"]
    assert {p.name for p in (published / "runs" / runs[0]).iterdir()} == {"results.json", "config.yaml", "train.log"}
    table = json.loads((published / "table.json").read_text())
    assert len(table["sessions"]) == 2 and table["wall_seconds"] > 0 and table["seed"] == 0
    assert table["command"].startswith("python -m adhoc_torchrl.reproduce") and table["machine"]["cores"] >= 1
    assert "| greedy | 5 | mcts |" in (published / "report.md").read_text()

    # the same command on a complete table runs nothing and publishes again
    third = reproduce(tmp_path, *QUICK)
    out, err = third.communicate(timeout=120)
    assert third.returncode == 0 and "3 already complete" in out, err


def test_a_bad_option_is_refused_in_one_line(tmp_path):
    for args, message in ((["--jobs", "0"], "--jobs=0 is invalid: must be an integer >= 1"),
                          (["agent=dqn"], "override 'agent=dqn' is invalid")):
        result = reproduce(tmp_path, *args)
        _, err = result.communicate(timeout=60)
        assert result.returncode == 2 and message in err
    assert not (tmp_path / "runs").exists()
