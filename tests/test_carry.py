"""Carrying a sweep to the next machine (adhoc_torchrl/experiment/carry.py): complete runs'
small files to runs/, unfinished runs' checkpoints to in-progress/, nothing already carried
lost, and a sweep restored from them goes on where it stood."""
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from adhoc_torchrl.experiment.carry import main

ROOT = Path(__file__).resolve().parents[1]


def make_run(runs: Path, name: str, *, complete: bool, checkpoint: bool = True, results: str = "{}",
             evaluating: dict | None = None) -> Path:
    """A run directory as the protocol leaves it, its files' contents naming the run."""
    run = runs / name
    (run / ".hydra").mkdir(parents=True)
    (run / ".hydra" / "config.yaml").write_text(f"run: {name}\n")
    (run / "progress.json").write_text(json.dumps({"episode": 200 if complete else 7, "episodes": 200,
                                                   "evaluated": [1, 50, 200] if complete else [1],
                                                   "schedule": [1, 50, 200], "complete": complete,
                                                   "evaluating": evaluating}))
    (run / "train.log").write_text(f"log of {name}\n")
    (run / "results.json").write_text(results)
    if checkpoint:
        (run / "checkpoint.pt").write_bytes(name.encode())
    if evaluating:
        (run / "evaluation.pt").write_bytes(b"snapshot")
    (run / "tensorboard").mkdir()
    (run / "tensorboard" / "events").write_bytes(b"events")
    return run


def tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*") if p.is_file()}


def test_complete_runs_carry_their_small_files_and_unfinished_ones_their_checkpoint(tmp_path, capsys):
    runs = tmp_path / "runs"
    make_run(runs, "mcts_greedy_5_seed0", complete=True, results='{"seed": 0}')
    make_run(runs, "mcts_greedy_5_seed1", complete=False,
             evaluating={"after_episodes": 50, "step": 12, "max_steps": 100, "episodes": 100, "ended": 40})
    make_run(runs, "mcts_greedy_5_seed2", complete=False)
    make_run(runs, "mcts_greedy_5_seed3", complete=False, checkpoint=False)
    (runs / "reproduce.json").write_text('{"sessions": []}')
    (runs / "sweep.log").write_text("the sweep's log\n")

    assert main([str(runs), str(tmp_path / "out")]) == 0
    out = tmp_path / "out"
    assert tree(out / "runs") == {f"mcts_greedy_5_seed0/{f}" for f in
                                  ("results.json", "progress.json", "train.log", ".hydra/config.yaml")}
    unfinished = {"results.json", "progress.json", "train.log", ".hydra/config.yaml", "checkpoint.pt",
                  "tensorboard/events"}
    assert tree(out / "in-progress") == {"reproduce.json",
                                         *(f"mcts_greedy_5_seed1/{f}" for f in unfinished | {"evaluation.pt"}),
                                         *(f"mcts_greedy_5_seed2/{f}" for f in unfinished)}
    assert (out / "in-progress" / "mcts_greedy_5_seed2" / "checkpoint.pt").read_bytes() == b"mcts_greedy_5_seed2"
    printed = capsys.readouterr().out
    assert printed.startswith("carried 1 complete (1 new or changed), 2 unfinished\n")
    assert "mcts_greedy_5_seed1: episode 7 of 200, evaluated after 1, evaluating after 50 (step 12, 40 of 100" in printed
    assert "mcts_greedy_5_seed2: episode 7 of 200, evaluated after 1\n" in printed
    assert printed.endswith("\nnot carried, no checkpoint yet: mcts_greedy_5_seed3\n")
    assert not list(out.rglob(".*.carrying")) and not list(out.rglob(".*.old"))


def test_a_later_carry_keeps_what_it_need_not_change_and_loses_nothing(tmp_path, capsys):
    runs, out = tmp_path / "runs", tmp_path / "out"
    make_run(runs, "a_seed0", complete=True, results='{"seed": 0}')
    make_run(runs, "a_seed1", complete=False)
    assert main([str(runs), str(out)]) == 0
    make_run(tmp_path / "elsewhere", "b_seed0", complete=False)  # carried from another machine
    shutil.copytree(tmp_path / "elsewhere" / "b_seed0", out / "in-progress" / "b_seed0")
    capsys.readouterr()

    # a sweep run again rewrites a complete run's .hydra and log, not its results: the copy stays
    (runs / "a_seed0" / ".hydra" / "config.yaml").write_text("a later launch\n")
    (runs / "a_seed0" / "train.log").write_text("log of a_seed0\nnothing to do\n")
    shutil.rmtree(runs / "a_seed1")  # a_seed1 completes
    make_run(runs, "a_seed1", complete=True, results='{"seed": 1}')
    assert main([str(runs), str(out)]) == 0
    assert capsys.readouterr().out.startswith("carried 2 complete (1 new or changed), 0 unfinished\n")
    assert (out / "runs" / "a_seed0" / ".hydra" / "config.yaml").read_text() == "run: a_seed0\n"
    assert (out / "runs" / "a_seed0" / "train.log").read_text() == "log of a_seed0\n"
    assert json.loads((out / "runs" / "a_seed1" / "results.json").read_text()) == {"seed": 1}
    assert not (out / "in-progress" / "a_seed1").exists()  # completed: no longer in progress
    assert (out / "in-progress" / "b_seed0" / "checkpoint.pt").read_bytes() == b"b_seed0"  # not in runs: kept

    # a second sweep, run beside the first in a directory of its own, carried to the same place
    make_run(tmp_path / "beside", "c_seed0", complete=True, results='{"seed": 0, "beside": true}')
    make_run(tmp_path / "beside", "c_seed1", complete=False)
    (tmp_path / "beside" / "reproduce.json").write_text('{"sessions": ["beside"]}')
    (runs / "reproduce.json").write_text('{"sessions": ["first"]}')
    assert main([str(runs), str(out)]) == 0 and main([str(tmp_path / "beside"), str(out), "--in-progress", "beside"]) == 0
    assert sorted(p.name for p in (out / "runs").iterdir()) == ["a_seed0", "a_seed1", "c_seed0"]
    assert tree(out / "beside") == {"reproduce.json", *(f"c_seed1/{f}" for f in ("results.json", "progress.json",
                                    "train.log", ".hydra/config.yaml", "checkpoint.pt", "tensorboard/events"))}
    assert json.loads((out / "in-progress" / "reproduce.json").read_text()) == {"sessions": ["first"]}


@pytest.mark.parametrize("args, message", [
    (["missing", "out"], "error: missing is not a directory: give the sweep directory (adhoc-reproduce's --runs)"),
    (["empty", "out"], "error: empty holds no run (no directory with a progress.json)"),
    (["runs", "runs"], "error: out=runs is the sweep directory itself: give another directory"),
    (["runs", "out", "--in-progress", "runs"], "error: --in-progress=runs is invalid: must be a folder name other"),
    (["runs", "out", "--in-progress", "a/b"], "error: --in-progress=a/b is invalid"),
])
def test_a_bad_directory_is_refused_in_one_line_and_writes_nothing(args, message, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "empty").mkdir()
    make_run(tmp_path / "runs", "a_seed0", complete=False)
    before = tree(tmp_path)
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith(message) and err.count("\n") == 1
    assert tree(tmp_path) == before


@pytest.mark.slow
def test_a_sweep_restored_from_a_carry_goes_on_where_it_stood(tmp_path):
    """An interrupted table, carried and restored into another directory, resumes its
    unfinished run from the checkpoint and publishes every run."""
    command = ["--agents", "mcts", "random", "--sizes", "5", "--teams", "greedy", "--jobs", "1", "--every", "1",
               "eval.episodes=4", "planner.playouts=16", "world.max_steps=30",
               "logger.tensorboard=false", "train.evaluate_after=[1,20]"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}

    def reproduce(runs: str) -> subprocess.Popen:
        return subprocess.Popen([sys.executable, "-m", "adhoc_torchrl.experiment.reproduce", "--runs", runs, "--out",
                                 "out", *command], cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)

    first = reproduce("first")
    progress = tmp_path / "first" / "0_mcts_greedy_5" / "progress.json"
    deadline = time.monotonic() + 300
    while not progress.exists() and time.monotonic() < deadline and first.poll() is None:  # a first checkpoint
        time.sleep(0.1)
    first.send_signal(signal.SIGTERM)
    _, err = first.communicate(timeout=180)
    assert first.returncode == 143 and progress.exists(), err
    stood = json.loads(progress.read_text())["episode"]
    assert 0 < stood < 20

    assert main([str(tmp_path / "first"), str(tmp_path / "carried")]) == 0
    moved = tmp_path / "moved"
    for part in ("runs", "in-progress"):
        if (tmp_path / "carried" / part).exists():
            shutil.copytree(tmp_path / "carried" / part, moved, dirs_exist_ok=True)
    second = reproduce("moved")
    out, err = second.communicate(timeout=600)
    assert second.returncode == 0, err
    assert "2/2 jobs complete" in out
    log = (moved / "0_mcts_greedy_5" / "train.log").read_text()
    assert f"resuming from its checkpoint after training episode {stood} of 20" in log
    assert len(json.loads((moved / "reproduce.json").read_text())["sessions"]) == 2
    assert {p.name for p in (tmp_path / "out" / "runs").iterdir()} == {"0_mcts_greedy_5", "1_random_greedy_5"}
