"""Run handling as a user meets it: one-line refusals that write nothing, resumes that
keep the record, interrupts with the shell's exit codes, one TensorBoard point per step."""
import ctypes
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from adhoc_torchrl import cli
from adhoc_torchrl.experiment.checkpoint import CHECKPOINT, Terminated, raise_pending, sigterm_as_interrupt
from adhoc_torchrl.experiment.config import compose_config
from adhoc_torchrl.experiment.protocol import Experiment, run
from adhoc_torchrl.experiment.switch_report import scalars
from adhoc_torchrl.machine import available_cores, machine_line
from adhoc_torchrl.testing.command_line import refused_in_one_line, train

ROOT = Path(__file__).resolve().parents[1]


def terminal_signals() -> None:
    """In the child, Ctrl-C as at a terminal: a test run in the background inherits SIGINT ignored."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def command(*args, cwd) -> subprocess.CompletedProcess:
    """The command line in-process, with Hydra's default directories unless ``args`` give them."""
    return train(*args, cwd=cwd, run=None)


def subprocess_train(*args, cwd) -> subprocess.CompletedProcess:
    """``python train.py`` in a process of its own."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, str(ROOT / "train.py"), *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=300)


@pytest.mark.parametrize(
    "arg, message",
    [
        ("device=cuda" if not torch.cuda.is_available() else "device=cuda:99", "is not available: this torch"),
        ("device=cudax", "device=cudax is invalid: choose cpu or cuda[:index]"),
        ("train.epsilon=abc", "train.epsilon='abc' is invalid: must be a finite number in [0, 1]"),
        ("eval.confidence=abc", "eval.confidence='abc' is invalid: must be a finite number in (0, 1)"),
        ("eval.confidence=nan", "eval.confidence=nan is invalid: must be a finite number in (0, 1)"),
        ("train.evaluate_after=5", "train.evaluate_after=5 is invalid: must be a non-empty, strictly increasing list of integers >= 1"),
        ("learner.world_model=foo", "learner.world_model='foo' is invalid: choose one of mse, categorical"),
        ("seed=99999999999999999999", "seed=99999999999999999999 is invalid: must be an integer in [0, "),
        ("planner.c=abc", "planner.c='abc' is invalid: must be a finite number >= 0"),
        ("world.prey_can_stay=maybe", "world.prey_can_stay='maybe' is invalid: must be true or false"),
        ("logger.tensorboard=maybe", "logger.tensorboard='maybe' is invalid: must be true or false"),
        ("planer.playouts=5", "planer.playouts is not a setting: did you mean planner.playouts?"),
        ("team.pathh=shortest", "team.pathh is not a setting: did you mean team.path?"),
    ],
)
def test_bad_values_are_one_line_and_write_nothing(arg, message, tmp_path):
    refused_in_one_line(command("agent=mcts", "team=aware", arg, cwd=tmp_path), message, tmp_path)  # no outputs/ either


@pytest.mark.skipif(os.geteuid() == 0 if hasattr(os, "geteuid") else False, reason="root writes anywhere")
def test_a_read_only_run_directory_is_one_line(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    result = command("eval.episodes=2", f"hydra.run.dir={locked}/run", cwd=tmp_path)
    locked.chmod(0o755)
    assert result.returncode == 1 and len(result.stderr.strip().splitlines()) == 1
    assert f"{locked}/run cannot be written: Permission denied" in result.stderr
    assert not (locked / "run").exists()


def test_a_run_directory_under_a_file_is_one_line(tmp_path):
    (tmp_path / "afile").write_text("")
    result = command("eval.episodes=2", "hydra.run.dir=afile/run", cwd=tmp_path)
    assert result.returncode == 1 and result.stderr.strip() == "error: afile/run cannot be written: Not a directory"
    assert [p.name for p in tmp_path.iterdir()] == ["afile"]


def test_a_bad_job_of_a_sweep_stops_the_sweep_before_it_starts(tmp_path):
    result = command("-m", "agent=handcoded", "eval.episodes=5,0", "hydra.sweep.dir=sweep", cwd=tmp_path)
    refused_in_one_line(result, "eval.episodes=0 is invalid", tmp_path)


def test_a_refused_resume_keeps_the_record_and_a_complete_run_is_left_alone(tmp_path):
    run(compose_config("agent=random", "eval.episodes=5"), tmp_path / "run", progress=False)
    record = {p: p.read_bytes() for p in (tmp_path / "run").rglob("*") if p.is_file()}
    stamps = {p: p.stat().st_mtime_ns for p in record}

    refused = command("agent=random", "eval.episodes=6", "hydra.run.dir=run", cwd=tmp_path)
    assert refused.returncode == 1
    assert refused.stderr.strip().endswith("belongs to another config: eval.episodes=5 there, 6 here")
    again = command("agent=random", "eval.episodes=5", "hydra.run.dir=run", cwd=tmp_path)
    assert again.returncode == 0 and again.stdout.strip() == "the run in run is complete: nothing to do"
    after = {p: p.read_bytes() for p in (tmp_path / "run").rglob("*") if p.is_file()}
    assert after == record and all(p.stat().st_mtime_ns == stamps[p] for p in after)


def test_a_complete_run_without_its_checkpoint_is_still_complete_and_still_checked(tmp_path):
    """The checkpoint of a complete run may be deleted to save space: results.json then
    tells that the run is complete, and of which config."""
    cfg = ("agent=mcts", "world=5", "train.evaluate_after=[1]", "eval.episodes=2", "planner.playouts=5")
    run(compose_config(*cfg), tmp_path / "run", progress=False)
    (tmp_path / "run" / "checkpoint.pt").unlink()
    record = {p: p.read_bytes() for p in (tmp_path / "run").rglob("*") if p.is_file()}

    again = command(*cfg, "hydra.run.dir=run", cwd=tmp_path)
    assert again.returncode == 0 and again.stdout.strip() == "the run in run is complete: nothing to do"
    refused = command(*cfg, "planner.playouts=6", "hydra.run.dir=run", cwd=tmp_path)
    assert refused.returncode == 1
    assert refused.stderr.strip().endswith("results.json belongs to another config: planner.playouts=5 there, 6 here")
    longer = command(*cfg[:2], "train.evaluate_after=[1,2]", *cfg[3:], "hydra.run.dir=run", cwd=tmp_path)
    assert longer.returncode == 1 and "has no checkpoint to resume from" in longer.stderr
    assert len(longer.stderr.strip().splitlines()) == 1
    assert {p: p.read_bytes() for p in (tmp_path / "run").rglob("*") if p.is_file()} == record


def interrupted_run(args, run_dir: Path, signum, cwd: Path) -> subprocess.CompletedProcess:
    """Start a run, send ``signum`` once its first checkpoint is written, wait for it."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    process = subprocess.Popen([sys.executable, str(ROOT / "train.py"), *args, f"hydra.run.dir={run_dir}"], cwd=cwd,
                               env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=terminal_signals)
    checkpoint = run_dir / "checkpoint.pt"
    deadline = time.monotonic() + 120
    while not checkpoint.exists() and time.monotonic() < deadline:  # training has begun
        time.sleep(0.05)
    process.send_signal(signum)
    stdout, stderr = process.communicate(timeout=120)
    return subprocess.CompletedProcess(process.args, process.returncode, stdout, stderr)


SLOW = ["agent=mcts", "world=5", "planner.playouts=64", "planner.precision=fp32", "eval.episodes=20", "logger.tensorboard=false"]


@pytest.fixture
def ctrl_c_raises():
    """Python's own Ctrl-C handler, whatever this process inherited (a background job's
    SIGINT is ignored, and ``sigterm_as_interrupt`` leaves it so: see below)."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


@pytest.mark.parametrize("signum, kind", [(signal.SIGTERM, Terminated), (signal.SIGINT, KeyboardInterrupt)])
def test_a_signal_dropped_where_it_landed_stops_the_run_at_the_next_safe_point(signum, kind, ctrl_c_raises):
    with sigterm_as_interrupt():
        try:  # as a ctypes callback (numba compiling) drops the exception
            os.kill(os.getpid(), signum)
            time.sleep(1)
        except KeyboardInterrupt:
            pass
        with pytest.raises(kind):
            raise_pending()
    raise_pending()  # outside: nothing pending


def test_an_interrupt_dropped_in_a_ctypes_callback_is_not_reported_but_other_errors_are(monkeypatch, ctrl_c_raises):
    """What Python reports as "exception ignored" from a callback (numba's compiler) reaches
    the hook before, except the pending interrupt, which the next safe point raises."""
    reported = []
    monkeypatch.setattr(sys, "unraisablehook", reported.append)

    @ctypes.CFUNCTYPE(None)
    def interrupted() -> None:
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(1)

    @ctypes.CFUNCTYPE(None)
    def failing() -> None:
        raise ValueError("not an interrupt")

    with sigterm_as_interrupt():
        interrupted()
        failing()
        with pytest.raises(KeyboardInterrupt):
            raise_pending()
    assert [type(report.exc_value) for report in reported] == [ValueError]


def test_an_ignored_sigint_stays_ignored():
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with sigterm_as_interrupt():
            assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, previous)


@pytest.mark.slow
@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_an_interrupt_exits_with_the_shells_code_and_says_how_to_resume(signum, code, tmp_path):
    result = interrupted_run(SLOW, tmp_path / "run", signum, tmp_path)
    assert result.returncode == code, result.stderr
    assert f"resume with hydra.run.dir={tmp_path / 'run'}" in result.stderr


@pytest.mark.slow
def test_resume_by_directory_after_sigterm_gives_the_uninterrupted_scores(tmp_path):
    args = ["agent=mcts", "world=5", "planner.playouts=16", "planner.precision=fp32", "eval.episodes=6", "world.max_steps=40",
            "train.evaluate_after=[2,4]"]
    straight = subprocess_train(*args, "hydra.run.dir=straight", cwd=tmp_path)
    assert straight.returncode == 0, straight.stderr
    assert interrupted_run(args, tmp_path / "cut", signal.SIGTERM, tmp_path).returncode == 143
    resumed = subprocess_train("resume=cut", cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr

    def scores(name):
        return [e["steps"] for e in json.loads((tmp_path / name / "results.json").read_text())["evaluations"]]

    assert scores("cut") == scores("straight")
    points = scalar_points(tmp_path / "cut")
    assert all(len(steps) == len(set(steps)) for steps in points.values()), points
    longer = subprocess_train("resume=cut", "train.evaluate_after=[2,4,5]", cwd=tmp_path)  # more checkpoints: it goes on
    assert longer.returncode == 0 and "after 5 training episodes" in longer.stdout, longer.stderr
    assert scores("cut")[:2] == scores("straight")
    changed = command("resume=cut", "planner.playouts=8", cwd=tmp_path)
    assert changed.returncode == 1 and "planner.playouts=16 there, 8 here" in changed.stderr
    assert command("resume=nowhere", cwd=tmp_path).stderr.strip() == (
        "error: resume=nowhere is not a run directory: it has no .hydra/overrides.yaml")


def scalar_points(run_dir: Path) -> dict[str, list[int]]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    accumulator = EventAccumulator(str(run_dir / "tensorboard"))
    accumulator.Reload()
    return {tag: [e.step for e in accumulator.Scalars(tag)] for tag in accumulator.Tags()["scalars"]}


def test_a_resumed_run_has_one_tensorboard_point_per_tag_and_step(tmp_path, monkeypatch):
    overrides = ("agent=mcts", "world='5'", "eval.episodes=4", "planner.playouts=8", "planner.precision=fp32", "world.max_steps=30",
                 "train.evaluate_after=[2,3]")
    original = Experiment.evaluate

    def interrupted(self, after):
        if after == 3:  # Ctrl-C as the last evaluation begins: episode 3 is logged and checkpointed
            raise KeyboardInterrupt
        return original(self, after)

    monkeypatch.setattr(Experiment, "evaluate", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run(compose_config(*overrides), tmp_path, progress=False)
    monkeypatch.setattr(Experiment, "evaluate", original)
    run(compose_config(*overrides), tmp_path, progress=False)
    points = scalar_points(tmp_path)
    assert points["train/steps"] == [1, 2, 3] and points["eval/mean"] == [2, 3]
    assert all(len(steps) == len(set(steps)) for steps in points.values()), points
    # episode 3's seconds came through the checkpoint to the evaluation after 3
    episode = scalars(tmp_path)["time/episode_seconds"]
    trained = [e["training_seconds"] for e in json.loads((tmp_path / "results.json").read_text())["evaluations"]]
    assert trained == pytest.approx([episode[1] + episode[2], episode[3]], rel=1e-5)


def test_a_run_resumed_from_a_checkpoint_without_training_seconds_records_them_as_unknown(tmp_path, monkeypatch):
    overrides = ("agent=mcts", "world='5'", "eval.episodes=4", "planner.playouts=8", "planner.precision=fp32",
                 "world.max_steps=30", "train.evaluate_after=[2,3,4]", "logger.tensorboard=false")
    original = Experiment.evaluate

    def interrupted(self, after):
        if after == 3:
            raise KeyboardInterrupt
        return original(self, after)

    monkeypatch.setattr(Experiment, "evaluate", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run(compose_config(*overrides), tmp_path, progress=False)
    state = torch.load(tmp_path / CHECKPOINT, weights_only=False)
    del state["training_seconds"]  # as a checkpoint that did not keep them
    torch.save(state, tmp_path / CHECKPOINT)
    monkeypatch.setattr(Experiment, "evaluate", original)
    trained = [e["training_seconds"] for e in run(compose_config(*overrides), tmp_path, progress=False)["evaluations"]]
    assert trained[0] > 0 and trained[1] is None and trained[2] > 0  # episode 3's are lost; episode 4's are its own


def test_an_evaluation_interrupted_half_way_resumes_where_it_stood(tmp_path, monkeypatch):
    from adhoc_torchrl.planning.policy import MCTSPolicy

    overrides = ("agent=mcts", "world='5'", "eval.episodes=6", "planner.playouts=16", "planner.precision=fp32",
                 "world.max_steps=40", "train.evaluate_after=[2]", "logger.tensorboard=false")
    searched = MCTSPolicy.forward
    calls = {"evaluation": 0, "stop_after": None}

    def counted(self, tensordict):  # evaluation searches several worlds at once, training one
        if tensordict.batch_size[0] > 1:
            calls["evaluation"] += 1
            if calls["evaluation"] == calls["stop_after"]:
                raise KeyboardInterrupt
        return searched(self, tensordict)

    monkeypatch.setattr(MCTSPolicy, "forward", counted)
    straight = run(compose_config(*overrides), tmp_path / "straight", progress=False)
    full = calls["evaluation"]
    assert full > 6
    calls.update(evaluation=0, stop_after=full // 2)
    with pytest.raises(KeyboardInterrupt):
        run(compose_config(*overrides), tmp_path / "cut", progress=False, snapshot_seconds=0)
    assert (tmp_path / "cut" / "evaluation.pt").exists()
    calls.update(evaluation=0, stop_after=None)
    resumed = run(compose_config(*overrides), tmp_path / "cut", progress=False, snapshot_seconds=0)
    assert resumed["evaluations"][0]["steps"] == straight["evaluations"][0]["steps"]
    # the snapshot kept the states played before it: the models are measured on the same ones
    measured = [{k: v for k, v in run["evaluations"][0]["truth"].items() if k != "seconds"} for run in (resumed, straight)]
    assert measured[0] == measured[1] and measured[0]["states"] > 0
    assert calls["evaluation"] == full - (full // 2 - 1)  # the searches after the snapshot, not all again
    assert not (tmp_path / "cut" / "evaluation.pt").exists()


@pytest.mark.slow
def test_a_run_says_where_it_is_and_each_score_as_it_comes_and_logs_them(tmp_path):
    result = subprocess_train("agent=dqn", "eval.episodes=3", "train.evaluate_after=[1,2]", "hydra.run.dir=run", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.strip().splitlines()
    # a single run's threads=auto is every core this process may use
    assert lines[0] == (f"run directory: {tmp_path / 'run'}; torch threads: {available_cores()} (threads=auto); "
                        f"{machine_line()}")
    assert "after 1 training episode:" in lines[1] and "after 2 training episodes:" in lines[2]
    assert "[torchrl]" not in result.stdout and "\x1b" not in result.stdout  # TorchRL's INFO lines stay off
    logged = (tmp_path / "run" / "train.log").read_text()
    assert all(line in logged for line in lines)


def test_help_lists_agents_teams_worlds_settings_and_the_report(tmp_path):
    from adhoc_torchrl.envs.options import MAX_SIZE, MIN_SIZE

    result = command("--help", cwd=tmp_path)
    assert result.returncode == 0
    for word in ("mcts", "plastic_nn", "dqn", "handcoded", "greedy", "aware", f"world.size=N, an integer in [{MIN_SIZE}, {MAX_SIZE}]",
                 "planner.playouts", "planner=lean", "docs/configuration.md", "adhoc_torchrl.experiment.report"):
        assert word in result.stdout, word


@pytest.mark.slow
def test_a_sweep_run_again_in_its_directory_resumes_its_jobs(tmp_path):
    args = ("-m", "agent=handcoded,random", "eval.episodes=4", "hydra.sweep.dir=sweep")
    first = subprocess_train(*args, cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    scores = {p.parent.name: p.read_text() for p in (tmp_path / "sweep").glob("*/results.json")}
    again = subprocess_train(*args, cwd=tmp_path)
    assert again.returncode == 0 and again.stdout.count("is complete: nothing to do") == 2
    assert {p.parent.name: p.read_text() for p in (tmp_path / "sweep").glob("*/results.json")} == scores


def test_a_sweep_s_failed_job_says_so_at_once_the_others_run_and_a_rerun_resumes_it(tmp_path, monkeypatch):
    from adhoc_torchrl.experiment import protocol

    args = ("-m", "agent=mcts", "world=5", "seed=0,1", "eval.episodes=3", "planner.playouts=8", "planner.precision=fp32",
            "world.max_steps=20", "train.evaluate_after=[1,3]", "logger.tensorboard=false")
    real = protocol.Experiment.train_episode

    def train_episode(self):
        if self.cfg.seed == 0 and self.episode == 1:  # after the checkpoint of episode 1
            raise RuntimeError("the disk went away")
        return real(self)

    monkeypatch.setattr(protocol.Experiment, "train_episode", train_episode)
    with pytest.raises(RuntimeError, match="the disk went away"):  # Hydra raises it once both jobs have run
        train(*args, cwd=tmp_path)
    failed, other = tmp_path / "sweep" / "0_mcts_greedy_5", tmp_path / "sweep" / "1_mcts_greedy_5"
    progress = json.loads((failed / "progress.json").read_text())
    assert progress["episode"] == 1 and progress["failed"]["error"] == "RuntimeError: the disk went away"
    log = (failed / "train.log").read_text()
    assert f"the run in {failed} failed: RuntimeError: the disk went away; the sweep goes on" in log and "Traceback" in log
    assert json.loads((other / "progress.json").read_text())["complete"] and (other / "results.json").exists()

    monkeypatch.setattr(protocol.Experiment, "train_episode", real)
    again = train(*args, cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    progress = json.loads((failed / "progress.json").read_text())
    assert progress["complete"] and "failed" not in progress
    assert "resuming from its checkpoint after training episode 1 of 3" in (failed / "train.log").read_text()


def test_the_docs_list_every_tensorboard_tag_the_runs_write(tmp_path):
    import re

    written = set()
    for i, agent in enumerate((["agent=mcts"], ["agent=mcts", "learner.world_model=categorical"],
                               ["agent=dqn", "agent.learning_starts=8"], ["agent=mcts_library"])):
        cfg = compose_config(*agent, "world='5'", "eval.episodes=3", "planner.playouts=8", "planner.precision=fp32", "world.max_steps=20",
                             "train.evaluate_after=[1,2]")
        run(cfg, tmp_path / str(i), progress=False)
        written |= set(scalar_points(tmp_path / str(i)))
    page = (ROOT / "docs" / "run-directory.md").read_text()
    paragraph = page.split("## TensorBoard tags", 1)[1].split("\n## ", 1)[0]
    listed = set(re.findall(r"`([a-z_]+/[a-z_/<>N]+)`", paragraph))
    written = {re.sub(r"final/mean_after_\d+", "final/mean_after_<N>", tag) for tag in written}
    written = {re.sub(r"library/belief_\d+", "library/belief_<i>", tag) for tag in written}
    assert written == listed, (written - listed, listed - written)


def test_the_command_line_checks_a_config_without_loading_torch():
    code = ("import sys; from adhoc_torchrl import cli; cli.preflight(['-m', 'agent=mcts,dqn', 'team=aware']); "
            "print('torch' in sys.modules)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                            env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert result.stdout.strip() == "False"


def test_the_command_lines_agents_and_teams_are_the_registries():
    from adhoc_torchrl.agents.registry import AGENTS
    from adhoc_torchrl.envs.options import TEAM_OPTIONS
    from adhoc_torchrl.envs.registry import TEAMS
    from adhoc_torchrl.experiment.config import group_options

    assert group_options("agent") == sorted(AGENTS) and group_options("team") == sorted(TEAMS) == sorted(TEAM_OPTIONS)


@pytest.mark.slow
def test_ctrl_c_while_torch_loads_is_one_line(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    child = subprocess.Popen([sys.executable, str(ROOT / "train.py"), *SLOW, "hydra.run.dir=run"], cwd=tmp_path,
                             env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=terminal_signals)
    deadline = time.monotonic() + 120
    while not (tmp_path / "run" / "train.log").exists() and time.monotonic() < deadline:
        time.sleep(0.01)  # Hydra has made the run directory: the run's own modules, torch among them, load now
    child.send_signal(signal.SIGINT)
    _, stderr = child.communicate(timeout=120)
    assert child.returncode == 130 and len(stderr.strip().splitlines()) == 1, stderr
    assert stderr.startswith("interrupted: ") and f"resume with hydra.run.dir={tmp_path / 'run'}" in stderr


@pytest.mark.slow
def test_ctrl_c_on_a_parallel_sweep_says_how_to_resume_it(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    args = ["-m", "hydra/launcher=parallel", *SLOW, "seed=0,1", "hydra.sweep.dir=sweep"]
    process = subprocess.Popen([sys.executable, str(ROOT / "train.py"), *args], cwd=tmp_path, env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                               preexec_fn=terminal_signals)
    deadline = time.monotonic() + 120
    while len(list((tmp_path / "sweep").glob("*/checkpoint.pt"))) < 2 and time.monotonic() < deadline:
        time.sleep(0.1)  # both jobs are training
    os.killpg(process.pid, signal.SIGINT)  # Ctrl-C reaches the whole foreground group
    _, stderr = process.communicate(timeout=120)
    lines = stderr.strip().splitlines()
    assert process.returncode == 130 and "Traceback" not in stderr and "leaked" not in stderr, stderr
    assert len(lines) <= 3 and "resume the sweep with the same command and the same hydra.sweep.dir" in lines[-1]


@pytest.mark.slow
def test_threads_auto_shares_the_cores_among_the_jobs_a_parallel_sweep_runs(tmp_path):
    result = subprocess_train("-m", "hydra/launcher=parallel", "hydra.launcher.n_jobs=2", "agent=handcoded,random",
                   "eval.episodes=2", "hydra.sweep.dir=sweep", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    logs = [log.read_text() for log in sorted((tmp_path / "sweep").glob("*/train.log"))]
    assert len(logs) == 2
    assert all(f"torch threads: {max(1, available_cores() // 2)} (threads=auto)" in log for log in logs)


def test_the_thread_count_changes_no_number(tmp_path):
    overrides = ("agent=mcts", "world='5'", "eval.episodes=8", "planner.playouts=32", "planner.precision=fp32",
                 "world.max_steps=40", "train.evaluate_after=[2]", "logger.tensorboard=false")
    one, two = (run(compose_config(*overrides, f"threads={n}"), tmp_path / str(n), progress=False) for n in (1, 2))
    assert one["evaluations"][0]["steps"] == two["evaluations"][0]["steps"]
    torch.set_num_threads(1)


def test_progress_json_says_how_far_the_run_and_its_evaluation_are(tmp_path, monkeypatch):
    from adhoc_torchrl.experiment import protocol

    monkeypatch.setattr(protocol, "PROGRESS_SECONDS", 0.0)
    told = []
    original = Experiment._progress

    def recorded(self, evaluating=None):
        original(self, evaluating)
        told.append(json.loads((self.run_dir / "progress.json").read_text()))

    monkeypatch.setattr(Experiment, "_progress", recorded)
    run(compose_config("agent=random", "world='5'", "eval.episodes=6", "train.evaluate_after=[1,2]",
                       "logger.tensorboard=false"), tmp_path, progress=False)
    under_way = [t["evaluating"] for t in told if t["evaluating"]]
    assert under_way and [u["step"] for u in under_way] == list(range(1, len(under_way) + 1))
    assert all(0 <= u["ended"] <= 6 and u["episodes"] == 6 and u["after_episodes"] == 0 for u in under_way)
    assert under_way[-1]["ended"] == 6  # the last step of the evaluation ends the last episode
    assert told[-1] == {"episode": 0, "episodes": 0, "evaluated": [1, 2], "schedule": [1, 2], "complete": True,
                        "evaluating": None}


def test_ctrl_c_that_hydras_clean_up_turns_into_another_error_is_still_an_interrupt(monkeypatch, tmp_path, capsys):
    def interrupted_read(*overrides, hydra=False):
        try:
            raise KeyboardInterrupt  # Ctrl-C mid-read
        finally:
            raise UnboundLocalError("cannot access local variable 'f' where it is not associated with a value")

    monkeypatch.setattr(cli, "compose_config", interrupted_read)
    assert cli.train(["agent=mcts", f"hydra.run.dir={tmp_path}/run"]) == 130
    assert capsys.readouterr().err == "interrupted before the run started: nothing was written\n"
    assert not list(tmp_path.iterdir())
