"""The one-command table (adhoc_torchrl/experiment/reproduce.py): it refuses bad input
before writing anything, runs, reports, says how long each job has left from the job's
own progress, and continues where an interrupted session left it."""
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from adhoc_torchrl.experiment import reproduce
from adhoc_torchrl.experiment.checkpoint import mark_failed
from adhoc_torchrl.experiment.reproduce import Job, Monitor, Pace, main

ROOT = Path(__file__).resolve().parents[1]
SMALL = ["eval.episodes=4", "planner.playouts=16", "world.max_steps=30", "train.evaluate_after=[1,3]",
         "logger.tensorboard=false"]
# the interrupted table: its mcts job trains long enough that the signal, sent once its first
# checkpoint exists, always lands part-way through its training
TRAINED = 20
QUICK = ["--agents", "mcts", "handcoded", "random", "--sizes", "5", "--teams", "greedy", "--jobs", "1", "--every", "1",
         *(arg for arg in SMALL if not arg.startswith("train.evaluate_after=")), f"train.evaluate_after=[1,{TRAINED}]"]


@pytest.mark.parametrize("args, message", [
    (["--jobs", "0"], "--jobs=0 is invalid: must be an integer >= 1"),
    (["--jobs", "two"], "--jobs=two is invalid: must be an integer >= 1"),
    (["--agents", "mcts", "nope"], "--agents nope is not available: choose one of dqn, handcoded, mcts, mcts_library, "
                                   "mcts_plus, mcts_true_team, plastic, plastic_nn, random"),
    (["--sizes", "7"], "--sizes 7 is not available: choose one of 5, 10, 20"),
    (["--teams", "nobody"], "--teams nobody is not available: choose one of"),
    (["--every", "0"], "--every=0 is invalid: must be a number > 0"),
    (["agent=dqn"], "override 'agent=dqn' is invalid"),
    (["eval.episodes=-5"], "eval.episodes=-5 is invalid: must be an integer >= 1"),
    (["planner.nope=1"], "planner.nope is not a setting"),
    (["--bogus"], "unrecognized arguments: --bogus"),
    (["--seeds", "0", "x"], "--seeds=x is invalid: must be integers >= 0"),
    (["--seeds", "0", "-1"], "--seeds=-1 is invalid: must be integers >= 0"),
    (["--seeds", "2", "1", "2"], "--seeds 2 is given twice: each seed once"),
    (["--seed", "1", "--seeds", "2", "3"], "--seed and --seeds both given: give one"),
    (["--seeds", "0", "1", "--seeds-at", "20=3"], "--seeds-at 20=3 is invalid: must be SIZE=COUNT with SIZE one of the "
                                                  "--sizes (20, 10, 5) and COUNT from 1 to 2 (the seeds given)"),
    (["--sizes", "5", "--seeds", "0", "1", "--seeds-at", "20=1"], "--seeds-at 20=1 is invalid"),
    (["--seeds", "0", "1", "--seeds-at", "5"], "--seeds-at 5 is invalid"),
    (["--one-seed", "nobody"], "--one-seed nobody is not available: choose one of dqn, handcoded"),
    (["--seeds", "0", str(2**63)], f"seed={2**63} is invalid"),
    (["--curve-checkpoints", "10", "200"], "--curve-checkpoints 200 is invalid: must be below the table's last "
                                           "checkpoint (200, train.evaluate_after=[1, 50, 200])"),
    (["--curve-checkpoints", "0"], "--curve-checkpoints=0 is invalid: must be integers >= 1"),
    (["--curve-checkpoints", "2", "train.evaluate_after=[1,2]"], "--curve-checkpoints 2 is invalid"),
    (["--curve-sizes", "7"], "--curve-sizes 7 is not available: choose one of 5, 10, 20"),
    (["--curve-agents", "nobody"], "--curve-agents nobody is not available"),
])
def test_a_bad_option_is_refused_in_one_line_and_writes_nothing(args, message, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["--runs", "runs", "--out", "out", *args]) == 2
    out, err = capsys.readouterr()
    assert out == "" and len(err.strip().splitlines()) == 1 and err.startswith("error: ") and message in err, err
    assert "usage:" not in err and list(tmp_path.iterdir()) == []


def test_a_one_job_rehearsal_runs_and_is_published(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("PYTHONPATH", str(ROOT))
    args = ["--runs", "runs", "--out", "out", "--agents", "random", "--sizes", "5", "--teams", "greedy", "--jobs", "1",
            *SMALL]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "1 jobs, 1 side by side" in out and "done: random greedy 5:" in out
    published = tmp_path / "out"
    assert {"report.md", "report.csv", "table.json", "chart_greedy_5.png"} <= {p.name for p in published.iterdir()}
    assert [p.name for p in (published / "runs").iterdir()] == ["0_random_greedy_5"]
    table = json.loads((published / "table.json").read_text())
    assert table["command"].startswith("python -m adhoc_torchrl.experiment.reproduce") and table["seed"] == 0
    assert table["overrides"] == SMALL and len(table["sessions"]) == 1 and table["machine"]["cores"] >= 1
    assert "| greedy | 5 | random |" in (published / "report.md").read_text()


def test_one_seed_is_the_whole_table_in_one_sweep_with_the_run_directories_of_one_seed():
    args = reproduce.parse(["--runs", "runs", "--jobs", "2", "--seed", "4"])
    assert [reproduce.sweep_arguments(args, sweep) for sweep in reproduce.sweeps(args)] == [[
        "-m", "agent=mcts,mcts_plus,mcts_true_team,plastic_nn,dqn,plastic,random,handcoded", "world=20,10,5", "team=greedy,aware",
        "seed=4", "hydra.sweep.dir=runs", "hydra/launcher=parallel", "hydra.launcher.n_jobs=2"]]
    assert reproduce.parse([]).seeds == [0] and not reproduce.parse([]).seeded


def test_seeds_of_one_seed_name_it_in_the_run_directories_so_a_table_of_seeds_can_grow_by_one():
    args = reproduce.parse(["--runs", "runs", "--jobs", "1", "--seeds", "4", "--agents", "mcts", "--sizes", "5",
                            "--teams", "greedy"])
    [sweep] = reproduce.sweeps(args)
    assert args.seeds == [4] and f"hydra.sweep.subdir={reproduce.SEEDED_SUBDIR}" in reproduce.sweep_arguments(args, sweep)
    assert [job.name for job in reproduce.sweep_jobs(args, sweep)] == ["mcts greedy 5 seed 4"]


def test_seeds_per_size_and_one_seed_agents_are_sweeps_of_their_own_the_costliest_first():
    args = reproduce.parse(["--seeds", "3", "1", "2", "--seeds-at", "20=2", "--one-seed", "plastic", "random",
                            "--agents", "mcts", "dqn", "plastic", "random", "--teams", "greedy"])
    plan = [(s.agents, s.sizes, s.seeds) for s in reproduce.sweeps(args)]
    assert plan == [(["mcts"], [20], [3, 1]), (["mcts"], [10, 5], [3, 1, 2]), (["dqn"], [20], [3, 1]),
                    (["dqn"], [10, 5], [3, 1, 2]), (["plastic", "random"], [20, 10, 5], [3])]
    jobs = [job.name for sweep in reproduce.sweeps(args) for job in reproduce.sweep_jobs(args, sweep)]
    assert jobs[:3] == ["mcts greedy 20 seed 3", "mcts greedy 20 seed 1", "mcts greedy 10 seed 3"]
    assert len(jobs) == len(set(jobs)) == 2 * (2 + 3 + 3) + 2 * 3
    arguments = reproduce.sweep_arguments(args, reproduce.sweeps(args)[0])
    assert "seed=3,1" in arguments and f"hydra.sweep.subdir={reproduce.SEEDED_SUBDIR}" in arguments


def test_curve_checkpoints_are_added_to_the_table_s_for_the_agents_and_sizes_chosen():
    args = reproduce.parse(["--agents", "mcts", "dqn", "random", "--curve-checkpoints", "25", "10", "--curve-sizes",
                            "10", "--one-seed", "random", "--seeds", "0", "1", "--teams", "greedy",
                            "train.evaluate_after=[1,50]", "eval.episodes=5"])
    plan = reproduce.sweeps(args)
    assert [(s.agents, s.sizes, s.curve) for s in plan] == [
        (["mcts"], [20], False), (["mcts"], [10], True), (["mcts"], [5], False), (["dqn"], [20], False),
        (["dqn"], [10], True), (["dqn"], [5], False), (["random"], [20, 10, 5], False)]
    curve, table = reproduce.sweep_arguments(args, plan[1]), reproduce.sweep_arguments(args, plan[0])
    assert curve[-2:] == ["eval.episodes=5", "train.evaluate_after=[1,10,25,50]"]
    assert table[-2:] == ["train.evaluate_after=[1,50]", "eval.episodes=5"]


def test_every_training_seed_is_scored_on_the_same_start_states(tmp_path):
    from adhoc_torchrl.experiment.config import compose_config
    from adhoc_torchrl.experiment.protocol import Experiment

    starts = [Experiment(compose_config("agent=handcoded", f"seed={seed}", *SMALL), tmp_path / str(seed),
                         progress=False).starts for seed in (0, 1)]
    assert torch.equal(starts[0], starts[1])


def test_several_seeds_run_apart_are_published_and_a_lost_run_is_run_again(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("PYTHONPATH", str(ROOT))
    args = ["--runs", "runs", "--out", "out", "--agents", "random", "handcoded", "--sizes", "5", "--teams", "greedy",
            "--jobs", "1", "--seeds", "0", "1", "--one-seed", "handcoded", "--curve-checkpoints", "2", *SMALL]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "3 jobs, 1 side by side in 2 sweeps one after another" in out
    assert "done: random greedy 5 seed 0:" in out and "done: random greedy 5 seed 1:" in out
    runs = tmp_path / "out" / "runs"
    assert sorted(p.name for p in runs.iterdir()) == ["handcoded_greedy_5_seed0", "random_greedy_5_seed0",
                                                      "random_greedy_5_seed1"]
    results = [json.loads((runs / name / "results.json").read_text()) for name in ("random_greedy_5_seed0",
                                                                                   "random_greedy_5_seed1")]
    assert [r["seed"] for r in results] == [0, 1]
    assert [e["after_episodes"] for e in results[0]["evaluations"]] == [1, 2, 3]  # a curve checkpoint added
    handcoded = json.loads((runs / "handcoded_greedy_5_seed0" / "results.json").read_text())
    assert [e["after_episodes"] for e in handcoded["evaluations"]] == [1, 3]  # --one-seed: not a curve agent
    assert results[0]["evaluations"][0]["steps"] != results[1]["evaluations"][0]["steps"]
    table = json.loads((tmp_path / "out" / "table.json").read_text())
    assert table["seeds"] == [0, 1] and table["one_seed"] == ["handcoded"] and "seed" not in table
    assert table["curve_checkpoints"] == [2] and table["curve_agents"] == ["random"]
    assert sorted((r["agent"], r["seed"]) for r in table["runs"]) == [("handcoded", 0), ("random", 0), ("random", 1)]
    report = (tmp_path / "out" / "report.md").read_text()
    assert "n = 2 seeds" in report and "| greedy | 5 | random | - | 2 | 2 |" in report
    assert (tmp_path / "out" / "curve_greedy_5.png").exists()

    kept = (tmp_path / "runs" / "random_greedy_5_seed0" / "results.json").read_bytes()
    shutil.rmtree(tmp_path / "runs" / "random_greedy_5_seed1")
    assert main(args) == 0  # the same command: the lost run again, the others skipped
    out = capsys.readouterr().out
    assert "2 already complete" in out and "done: random greedy 5 seed 1:" in out and "seed 0:" not in out
    assert (tmp_path / "runs" / "random_greedy_5_seed0" / "results.json").read_bytes() == kept
    again = json.loads((runs / "random_greedy_5_seed1" / "results.json").read_text())
    assert [e["steps"] for e in again["evaluations"]] == [e["steps"] for e in results[1]["evaluations"]]

    after_seeds = args.index("--seeds") + 3
    grown = [*args[:after_seeds], "2", *args[after_seeds:]]  # --seeds 0 1 2: the sweeps' job numbers move
    assert main(grown) == 0
    out = capsys.readouterr().out
    assert "3 already complete" in out and "done: random greedy 5 seed 2:" in out and "seed 1:" not in out
    assert (tmp_path / "runs" / "random_greedy_5_seed0" / "results.json").read_bytes() == kept
    grown_table = json.loads((tmp_path / "out" / "table.json").read_text())
    assert "--seeds 0 1 --" in table["command"] and "--seeds 0 1 2 --" in grown_table["command"]
    assert [s["command"] for s in grown_table["sessions"]] == [table["command"]] * 2 + [grown_table["command"]]


def test_time_left_is_the_jobs_own_pace_since_it_first_moved():
    pace = Pace(None)
    pace.observe(None, now=10.0)  # not started
    assert not pace.running and pace.seconds_left() is None
    pace.observe(0.1, now=20.0)  # first seen moving
    assert pace.running and pace.seconds_left() is None  # one point: no pace yet
    pace.observe(0.3, now=120.0)  # 0.2 in 100 s
    assert pace.seconds_left() == pytest.approx(0.7 * 100 / 0.2)
    pace.observe(1.0, now=300.0)
    assert not pace.running


def write_progress(runs: Path, name: str, episode: int, evaluated: list[int], complete: bool = False) -> None:
    (runs / name).mkdir(parents=True, exist_ok=True)
    (runs / name / "progress.json").write_text(json.dumps({
        "episode": episode, "episodes": 10, "evaluated": evaluated, "schedule": [1, 10], "complete": complete,
        "evaluating": None}))


def test_the_status_line_estimates_each_running_job_and_counts_a_stalled_one_as_waiting(tmp_path, monkeypatch):
    now = [0.0]
    monkeypatch.setattr(reproduce.time, "monotonic", lambda: now[0])
    jobs = [Job("mcts", "greedy", 5), Job("dqn", "greedy", 5), Job("plastic", "greedy", 5)]
    write_progress(tmp_path, "1_dqn_greedy_5", episode=4, evaluated=[1])  # left part-way by an earlier session
    monitor = Monitor(jobs, tmp_path)
    write_progress(tmp_path, "0_mcts_greedy_5", episode=1, evaluated=[1])
    now[0] = 60.0
    line = monitor.line()  # mcts seen moving once, dqn unchanged
    assert "mcts greedy 5 (episode 1/10, evaluated 1/2; estimating)" in line and "dqn" not in line
    assert line.endswith("; 2 to run after them")
    write_progress(tmp_path, "0_mcts_greedy_5", episode=3, evaluated=[1])
    now[0] = 120.0
    line = monitor.line()  # mcts trained 2 of 10 episodes (0.3 of its progress) in 60 s
    left = (1 - (0.3 * 0.3 + 0.7 * 0.5)) * 60 / (0.3 * 0.2)
    assert f"about {reproduce.clock(left)} left" in line and line.startswith("[0:02] 0/3 jobs complete")


def test_a_job_that_fails_in_this_session_is_told_once_and_not_counted_as_running(tmp_path, monkeypatch):
    now = [0.0]
    monkeypatch.setattr(reproduce.time, "monotonic", lambda: now[0])
    jobs = [Job("mcts", "greedy", 5), Job("dqn", "greedy", 5), Job("plastic", "greedy", 5)]
    write_progress(tmp_path, "1_dqn_greedy_5", episode=4, evaluated=[1])
    earlier = tmp_path / "1_dqn_greedy_5" / "progress.json"  # an earlier session's failure: dqn is still to run
    earlier.write_text(json.dumps({**json.loads(earlier.read_text()), "failed": {"error": "OSError: old", "at": 1.0}}))
    monitor = Monitor(jobs, tmp_path)
    write_progress(tmp_path, "0_mcts_greedy_5", episode=1, evaluated=[1])
    now[0] = 60.0
    assert monitor.finished_since() == [] and "running: mcts greedy 5 (episode 1/10" in monitor.line()
    mark_failed(tmp_path / "0_mcts_greedy_5", "RuntimeError: boom")
    now[0] = 120.0
    assert monitor.finished_since() == ["failed: mcts greedy 5: RuntimeError: boom"]
    assert monitor.finished_since() == []  # told once
    assert monitor.line() == "[0:02] 0/3 jobs complete; running: starting; 2 to run after them; failed: mcts greedy 5"


def write_results(runs: Path, seed: int, parts: list[tuple[float | None, float]], schedule=(1, 10), learns=True) -> None:
    """A seed's results.json with the (training seconds, evaluation seconds) of each checkpoint it reached."""
    run_dir = runs / f"mcts_greedy_5_seed{seed}"
    run_dir.mkdir(parents=True, exist_ok=True)
    evaluations = [{"after_episodes": after, "training_seconds": training, "seconds": seconds}
                   for after, (training, seconds) in zip(schedule, parts)]
    (run_dir / "results.json").write_text(json.dumps({
        "seed": seed, "learns": learns, "config": {"train": {"evaluate_after": list(schedule)}},
        "evaluations": evaluations}))


def test_a_jobs_parts_are_weighted_by_what_they_took_its_cells_complete_seeds(tmp_path):
    write_results(tmp_path, 0, [(10.0, 300.0), (90.0, 20.0)])
    write_results(tmp_path, 1, [(30.0, 500.0), (70.0, 40.0)])
    write_results(tmp_path, 3, [(None, 900.0), (5.0, 900.0)])  # resumed from a checkpoint that kept no seconds
    write_results(tmp_path, 4, [(1.0, 900.0)])  # not complete
    write_results(tmp_path, 5, [(1.0, 900.0), (1.0, 900.0)], schedule=(1, 20))  # another schedule, fewer runs
    write_results(tmp_path, 6, [(0.0, 900.0), (0.0, 900.0)], learns=False)  # one evaluation copied to both
    job = Job("mcts", "greedy", 5, seed=2)
    costs = reproduce.Costs.of_cell(job, tmp_path)
    assert (costs.schedule, costs.training, costs.evaluation, costs.runs) == ([1, 10], [20.0, 80.0], [400.0, 30.0], 2)
    assert reproduce.Costs.of_cell(Job("mcts", "greedy", 5), tmp_path) is None  # a table of one seed
    halfway = {"episode": 1, "episodes": 10, "evaluated": [], "schedule": [1, 10], "complete": False,
               "evaluating": {"after_episodes": 1, "step": 250, "max_steps": 500, "episodes": 100, "ended": 50}}
    assert job.done_fraction(halfway, costs) == pytest.approx((20 + 0.5 * 400) / 530)
    trained = {**halfway, "episode": 5, "evaluated": [1], "evaluating": None}
    assert job.done_fraction(trained, costs) == pytest.approx((20 + 400 + 80 * 4 / 9) / 530)
    other = {**halfway, "schedule": [1, 5, 10]}  # not the cell's schedule: the fixed shares
    assert job.done_fraction(other, costs) == job.done_fraction(other)


def test_the_time_left_follows_the_cells_costs(tmp_path, monkeypatch):
    now = [0.0]
    monkeypatch.setattr(reproduce.time, "monotonic", lambda: now[0])
    write_results(tmp_path, 0, [(20.0, 400.0), (80.0, 30.0)])
    job = Job("mcts", "greedy", 5, seed=1)
    progress = {"episode": 1, "episodes": 10, "evaluated": [], "schedule": [1, 10], "complete": False,
                "evaluating": {"after_episodes": 1, "step": 0, "max_steps": 500, "episodes": 100, "ended": 0}}
    (tmp_path / "mcts_greedy_5_seed1").mkdir()
    (tmp_path / "mcts_greedy_5_seed1" / "progress.json").write_text(json.dumps({**progress, "episode": 0, "evaluating": None}))
    monitor = Monitor([job], tmp_path)
    (tmp_path / "mcts_greedy_5_seed1" / "progress.json").write_text(json.dumps(progress))
    now[0] = 60.0
    monitor.line()  # first seen moving: trained episode 1
    progress["evaluating"] |= {"step": 250, "ended": 50}
    (tmp_path / "mcts_greedy_5_seed1" / "progress.json").write_text(json.dumps(progress))
    now[0] = 120.0
    # half the evaluation after 1 (200 of the cell's 530 s) in 60 s: the other 310 s of it take 93 s
    assert f"about {reproduce.clock(93.0)} left" in monitor.line()
    assert monitor.paces[job.name].seconds_left() == pytest.approx(93.0)  # the fixed shares: 272 s


@pytest.mark.slow
@pytest.mark.parametrize("extra, runs", [
    ([], ["0_mcts_greedy_5", "1_handcoded_greedy_5", "2_random_greedy_5"]),
    (["--seeds", "0", "1", "--one-seed", "handcoded", "random"],
     ["handcoded_greedy_5_seed0", "mcts_greedy_5_seed0", "mcts_greedy_5_seed1", "random_greedy_5_seed0"]),
], ids=["one seed", "two seeds"])
def test_an_interrupted_table_continues_and_is_published(extra, runs, tmp_path):
    def start(*args: str) -> subprocess.Popen:
        env = {**os.environ, "PYTHONPATH": str(ROOT)}
        return subprocess.Popen([sys.executable, "-m", "adhoc_torchrl.experiment.reproduce", "--runs", "runs", "--out",
                                 "out", *args], cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True)

    command = [*QUICK, *extra]
    first = start(*command)
    progress = tmp_path / "runs" / next(r for r in runs if "mcts" in r) / "progress.json"  # the first mcts job
    deadline = time.monotonic() + 120
    while not progress.exists() and time.monotonic() < deadline:  # the first job has a checkpoint
        time.sleep(0.1)
    first.send_signal(signal.SIGTERM)
    out, err = first.communicate(timeout=180)
    assert first.returncode == 143, err
    assert "interrupted: run the same command again to continue" in err
    assert not (tmp_path / "out").exists()
    episode = json.loads(progress.read_text())["episode"]
    assert episode < TRAINED  # stopped part-way

    second = start(*command)
    out, err = second.communicate(timeout=900)  # a guard against a hang: two seeds train two mcts jobs
    assert second.returncode == 0, err
    assert f"{len(runs)}/{len(runs)} jobs complete" in out
    assert f"done: mcts greedy 5{' seed 0' if extra else ''}:" in out
    log = (tmp_path / "runs" / "sweep.log").read_text()
    assert "resuming" in log.lower() or log.count("run directory: ") > len(runs)  # the mcts job ran twice, resumed

    published = tmp_path / "out"
    assert {"report.md", "report.csv", "table.json", "chart_greedy_5.png"} <= {p.name for p in published.iterdir()}
    assert sorted(p.name for p in (published / "runs").iterdir()) == runs
    assert {p.name for p in (published / "runs" / runs[0]).iterdir()} == {"results.json", "config.yaml", "train.log"}
    table = json.loads((published / "table.json").read_text())
    assert len(table["sessions"]) == 2 and table["wall_seconds"] > 0 and table["seeds"] == ([0, 1] if extra else [0])
    assert table.get("seed") == (None if extra else 0)
    assert table["command"].startswith("python -m adhoc_torchrl.experiment.reproduce")
    assert "| greedy | 5 | mcts |" in (published / "report.md").read_text()

    # the same command on a complete table runs nothing and publishes again
    third = start(*command)
    out, err = third.communicate(timeout=120)
    assert third.returncode == 0 and f"{len(runs)} already complete" in out, err


@pytest.mark.skipif(not Path("/proc/self/autogroup").exists(), reason="no autogroup scheduling here")
def test_the_sweep_s_scheduling_group_keeps_the_command_s_nice(tmp_path):
    # a process 7 nicer than the tests starts a child in a session of its own, as the table
    # starts its sweep; a new session's group is at nice 0 unless keep_priority moves it
    code = ("import os, subprocess, sys; print(os.nice(7)); "
            "from adhoc_torchrl.experiment.reproduce import keep_priority; "
            "child = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(30)'], start_new_session=True); "
            "keep_priority(child.pid); print(open(f'/proc/{child.pid}/autogroup').read()); child.kill()")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    nice, *group = done.stdout.split()
    assert int(nice) > 0 and group[-2:] == ["nice", nice]
