"""agent=dqn: TorchRL's DQN in the ad hoc slot, trained through the protocol loop."""
import io

import pytest
import torch
from tensordict import TensorDict

from adhoc_torchrl.agents.registry import AGENTS
from adhoc_torchrl.agents.dqn import DQNAgent
from adhoc_torchrl.experiment.config import ConfigError, compose_config, validate
from adhoc_torchrl.experiment.evaluation import evaluation_start_states
from adhoc_torchrl.experiment.protocol import CHECKPOINT, Experiment, run
from adhoc_torchrl.testing.command_line import train

QUIET = ("logger.tensorboard=false",)
# Small and quick: 5x5, epsilon annealed within the first dozen episodes.
QUICK = ("agent=dqn", "world='5'", "agent.eps_steps=600", "agent.learning_starts=64", *QUIET)


def test_policy_writes_a_greedy_action_at_any_batch_size():
    cfg = compose_config("agent=dqn", "world='5'")
    agent = AGENTS["dqn"](cfg, Experiment(cfg, None).env)
    assert isinstance(agent, DQNAgent) and agent.learns
    for batch in (1, 7, 100):
        positions = evaluation_start_states(batch, 5, seed=batch)
        out = agent.policy(TensorDict(positions=positions, batch_size=[batch]))
        assert out["action"].shape == (batch,) and out["action"].dtype == torch.long
        assert torch.equal(out["action"], out["action_value"].argmax(-1))
        assert not out["action_value"].requires_grad
        explored = agent.explore(TensorDict(positions=positions, batch_size=[batch]))["action"]
        assert explored.shape == (batch,) and ((explored >= 0) & (explored < 4)).all()


@pytest.mark.slow
def test_learns_to_beat_random_on_the_same_start_states(tmp_path):
    after = ("train.evaluate_after=[30]", "eval.episodes=50")
    dqn = run(compose_config(*QUICK, *after), tmp_path / "dqn", progress=False)
    rand = run(compose_config("agent=random", "world='5'", *after, *QUIET), tmp_path / "random", progress=False)
    assert dqn["start_states_sha1"] == rand["start_states_sha1"]
    learned, baseline = dqn["evaluations"][0], rand["evaluations"][0]
    assert learned["capped"] == 0
    # Seeds 0..5 measured 17.5..27.6 steps against random's 47.6 on these starts.
    assert learned["mean"] < 0.75 * baseline["mean"], (learned["mean"], baseline["mean"])
    assert dqn["trained_episodes"] == 30


@pytest.mark.slow
@pytest.mark.parametrize("target", ["target_update=5", "target_update=soft"])
def test_resume_is_exact(tmp_path, monkeypatch, target):
    # A tiny buffer that wraps round, frequent target updates, epsilon still annealing.
    cfg = compose_config(
        *QUICK, f"agent.{target}", "agent.capacity=60", "agent.learning_starts=16", "agent.batch_size=16",
        "train.evaluate_after=[2,5]", "eval.episodes=10",
    )
    whole = run(cfg, tmp_path / "whole", progress=False)

    calls = {"n": 0}
    original = Experiment.train_episode

    def interrupted(self):
        calls["n"] += 1
        if calls["n"] == 4:
            raise KeyboardInterrupt
        return original(self)

    monkeypatch.setattr(Experiment, "train_episode", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run(cfg, tmp_path / "split", progress=False)
    monkeypatch.setattr(Experiment, "train_episode", original)
    state = torch.load(tmp_path / "split" / CHECKPOINT, weights_only=False)
    assert state["episode"] == 3 and len(state["agent"]["transitions"]) == 60  # the buffer has wrapped
    split = run(cfg, tmp_path / "split", progress=False)

    assert [e["steps"] for e in split["evaluations"]] == [e["steps"] for e in whole["evaluations"]]
    ends = [torch.load(tmp_path / d / CHECKPOINT, weights_only=False)["agent"] for d in ("whole", "split")]
    for key in ("env_steps", "updates", "updater_counter", "writer"):
        assert ends[0][key] == ends[1][key]
    assert ends[0]["updates"] > 0
    for key, value in ends[0]["loss"].items():
        assert torch.equal(value, ends[1]["loss"][key]), key
    assert torch.equal(ends[0]["egreedy"]["eps"], ends[1]["egreedy"]["eps"])
    assert (ends[0]["transitions"] == ends[1]["transitions"]).all()


def test_epsilon_anneals_per_environment_step_and_is_logged():
    cfg = compose_config(*QUICK, "agent.eps_steps=100", "agent.eps_end=0.1")
    experiment = Experiment(cfg, None)
    first = experiment.train_episode()
    assert first["train/epsilon"] == pytest.approx(0.9)
    steps = first["train/steps"]
    second = experiment.train_episode()
    assert second["train/epsilon"] == pytest.approx(max(0.1, 0.9 - 0.8 * steps / 100), abs=1e-5)
    assert "loss/q" in second or second["data/transitions"] < 64


@pytest.mark.parametrize(
    "override, message",
    [
        ("agent.lr=-1", "agent.lr=-1.0 is invalid: must be a finite number > 0"),
        ("agent.gamma=1.0", "agent.gamma=1.0 is invalid: must be a finite number in [0, 1)"),
        ("agent.hidden=0", "agent.hidden=0 is invalid: must be an integer >= 1"),
        ("agent.target_update=fast", "agent.target_update='fast' is invalid: must be an integer >= 1 or soft"),
        ("agent.eps_end=0.95", "agent.eps_end=0.95 is invalid: must be <= agent.eps_init=0.9"),
        ("agent.loss_function=huber", "agent.loss_function='huber' is invalid: choose one of l2, l1, smooth_l1"),
        ("agent.updates_per_step=0", "agent.updates_per_step=0.0 is invalid: must be a finite number > 0"),
    ],
)
def test_bad_hyperparameters_are_one_line_errors(override, message):
    cfg = compose_config("agent=dqn", override)
    with pytest.raises(ConfigError) as error:
        validate(cfg)
    assert message in str(error.value) and "\n" not in str(error.value)
    with pytest.raises(ValueError, match="is invalid"):  # building it directly fails the same way
        Experiment(cfg, None)


def test_bad_hyperparameter_on_the_command_line(tmp_path):
    result = train("agent=dqn", "agent.lr=0", cwd=tmp_path)
    lines = result.stderr.strip().splitlines()
    assert result.returncode != 0 and len(lines) == 1 and "agent.lr=0.0 is invalid: must be a finite number > 0" in lines[0], result.stderr


def test_checkpoint_holds_the_transitions_not_the_whole_storage():
    experiment = Experiment(compose_config(*QUICK), None)  # capacity 100000
    experiment.train_episode()
    state = experiment.agent.state_dict()
    buffer = io.BytesIO()
    torch.save(state["transitions"], buffer)
    assert len(state["transitions"]) == experiment.agent.env_steps
    assert len(buffer.getvalue()) < 1000 * experiment.agent.env_steps + 100_000  # a view would save 100000 rows
