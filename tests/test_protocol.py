import json

import pytest
import torch

from adhoc_torchrl.experiment.checkpoint import CheckpointError
from adhoc_torchrl.experiment.protocol import CHECKPOINT, Experiment, run
from adhoc_torchrl.experiment.config import compose_config
from adhoc_torchrl.experiment.switch_report import scalars


def test_non_learning_agent_is_evaluated_once_for_every_checkpoint(tmp_path):
    cfg = compose_config("agent=handcoded", "world='5'", "eval.episodes=20", "train.evaluate_after=[1,3]")
    results = run(cfg, tmp_path, progress=False)
    assert [e["after_episodes"] for e in results["evaluations"]] == [1, 3]
    assert results["evaluations"][0]["steps"] == results["evaluations"][1]["steps"]
    assert results["trained_episodes"] == 0 and not results["learns"]
    assert json.loads((tmp_path / "results.json").read_text())["evaluations"][0]["mean"] == results["evaluations"][0]["mean"]


def test_corrupt_checkpoint_is_a_clear_error_and_is_kept(tmp_path):
    cfg = compose_config("agent=random", "eval.episodes=5")
    (tmp_path / CHECKPOINT).write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="corrupt or truncated"):
        run(cfg, tmp_path, progress=False)
    assert (tmp_path / CHECKPOINT).read_bytes() == b"not a checkpoint"
    assert not (tmp_path / "results.json").exists()


def test_checkpoint_of_another_config_is_refused(tmp_path):
    first = Experiment(compose_config("agent=random", "eval.episodes=5", "seed=1"), tmp_path)
    torch.save(first.state_dict(), tmp_path / CHECKPOINT)
    with pytest.raises(CheckpointError, match=r"another config: seed=1 there, 2 here"):
        run(compose_config("agent=random", "eval.episodes=5", "seed=2"), tmp_path, progress=False)


FAST = ("world='5'", "eval.episodes=6", "planner.playouts=16", "world.max_steps=60", "train.evaluate_after=[1,3]")


def event_tags(run_dir):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    tags = set()
    for events in (run_dir / "tensorboard").glob("events.out.tfevents.*"):
        accumulator = EventAccumulator(str(events))
        accumulator.Reload()
        tags |= set(accumulator.Tags()["scalars"])
    return tags


@pytest.mark.parametrize("agent", ["handcoded", "random", "plastic", "mcts", "mcts_plus", "mcts_true_team",
                                   *(pytest.param(a, marks=pytest.mark.slow) for a in ("plastic_nn", "mcts_library"))])
def test_end_to_end_run_directory(agent, tmp_path):
    results = run(compose_config(f"agent={agent}", *FAST), tmp_path, progress=False)
    assert [e["after_episodes"] for e in results["evaluations"]] == [1, 3]
    assert all(len(e["steps"]) == 6 for e in results["evaluations"])
    assert (tmp_path / "results.json").exists() and (tmp_path / CHECKPOINT).exists()
    tags = event_tags(tmp_path)
    assert {"eval/mean", "eval/low", "eval/high", "eval/capped", "time/eval_seconds"} <= tags
    trained = [e["training_seconds"] for e in results["evaluations"]]
    if not results["learns"]:
        assert trained == [0.0, 0.0]
    else:
        assert results["trained_episodes"] == 3
        # each checkpoint's training seconds: its own episodes' as TensorBoard has them
        episode = scalars(tmp_path)["time/episode_seconds"]
        assert trained == pytest.approx([episode[1], episode[2] + episode[3]], rel=1e-5)
        assert {"train/steps", "time/episode_seconds", "loss/capture", "heldout/world/prey_exact"} <= tags
        # the agent told the true team learns no teammate model, so it scores none
        learned_teammates = {"loss/teammate", "heldout/teammate/accuracy"}
        assert learned_teammates.isdisjoint(tags) if agent == "mcts_true_team" else learned_teammates <= tags
    if agent == "mcts_library":
        assert {"library/models", "library/belief_0", "library/current", "library/spawned", "library/explained"} <= tags


@pytest.mark.slow
@pytest.mark.parametrize("agent", ["mcts", "mcts_true_team"])
def test_interrupted_run_resumes_to_the_same_numbers(agent, tmp_path, monkeypatch):
    overrides = (f"agent={agent}", *FAST, "train.evaluate_after=[2,4]")
    straight = run(compose_config(*overrides), tmp_path / "straight", progress=False)

    calls = {"n": 0}
    original = Experiment.train_episode

    def interrupted(self):
        calls["n"] += 1
        if calls["n"] == 4:  # Ctrl-C during the 4th episode: the 3rd one's checkpoint stands
            raise KeyboardInterrupt
        return original(self)

    monkeypatch.setattr(Experiment, "train_episode", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run(compose_config(*overrides), tmp_path / "resumed", progress=False)
    assert torch.load(tmp_path / "resumed" / CHECKPOINT, weights_only=False)["episode"] == 3
    monkeypatch.setattr(Experiment, "train_episode", original)
    resumed = run(compose_config(*overrides), tmp_path / "resumed", progress=False)
    assert [e["steps"] for e in resumed["evaluations"]] == [e["steps"] for e in straight["evaluations"]]


@pytest.mark.slow
def test_the_true_team_agent_gives_the_same_numbers_for_the_same_seed(tmp_path):
    overrides = ("agent=mcts_true_team", "world='5'", "eval.episodes=4", "planner.playouts=8", "world.max_steps=20",
                 "train.evaluate_after=[2]", "logger.tensorboard=false")
    first, again, other = (run(compose_config(*overrides, f"seed={seed}"), tmp_path / name, progress=False)
                           for name, seed in (("first", 0), ("again", 0), ("other", 1)))
    assert first["evaluations"][0]["steps"] == again["evaluations"][0]["steps"]
    models = [torch.load(tmp_path / name / CHECKPOINT, weights_only=False)["agent"]["learner"]["world_model"]
              for name in ("first", "again", "other")]
    assert all(torch.equal(models[0][key], models[1][key]) for key in models[0])
    # another seed trains on other episodes: the same start states, another world model
    assert first["start_states_sha1"] == other["start_states_sha1"]
    assert not all(torch.equal(models[0][key], models[2][key]) for key in models[0])


def test_a_team_switch_mid_run_changes_the_team_without_notice(tmp_path):
    """Under train.team_schedule the agent trains with one team, then another; each
    checkpoint is evaluated with the team of its moment, on the same start states."""
    small = ("agent=dqn", "world='5'", "eval.episodes=6", "world.max_steps=40", "logger.tensorboard=false")
    switched = run(compose_config(*small, "train.team_schedule=[[greedy,3],[aware,2]]", "train.evaluate_after=[3,5]"),
                   tmp_path / "switched", progress=False)
    greedy_only = run(compose_config(*small, "team=greedy", "train.evaluate_after=[3,5]"), tmp_path / "greedy",
                      progress=False)
    before, after = switched["evaluations"]
    assert (before["team"], after["team"]) == ("greedy", "aware") and switched["team"] == "greedy_then_aware"
    assert before["steps"] == greedy_only["evaluations"][0]["steps"]  # the same run until the switch
    assert after["steps"] != greedy_only["evaluations"][1]["steps"]  # then another team played and was scored
    assert switched["start_states_sha1"] == greedy_only["start_states_sha1"]


def test_a_switched_run_resumes_with_the_team_of_its_episode(tmp_path, monkeypatch):
    overrides = ("agent=dqn", "world='5'", "eval.episodes=6", "world.max_steps=40", "logger.tensorboard=false",
                 "train.team_schedule=[[greedy,2],[aware,3]]", "train.evaluate_after=[1,5]")
    straight = run(compose_config(*overrides), tmp_path / "straight", progress=False)
    original = Experiment.train_episode

    def cut(self):
        if self.episode == 3:  # after the switch
            raise KeyboardInterrupt
        return original(self)

    monkeypatch.setattr(Experiment, "train_episode", cut)
    with pytest.raises(KeyboardInterrupt):
        run(compose_config(*overrides), tmp_path / "cut", progress=False)
    monkeypatch.setattr(Experiment, "train_episode", original)
    resumed = run(compose_config(*overrides), tmp_path / "cut", progress=False)
    assert [e["steps"] for e in resumed["evaluations"]] == [e["steps"] for e in straight["evaluations"]]


@pytest.mark.parametrize("agent", ["random", "handcoded", "plastic", "plastic_nn", "mcts", "mcts_plus", "mcts_true_team", "mcts_library", "dqn"])
def test_every_agent_is_an_agent_and_building_a_run_leaves_torch_as_it_was(agent, tmp_path):
    from adhoc_torchrl.agents.base import Agent

    torch.manual_seed(123)
    rng, threads, dtype = torch.get_rng_state(), torch.get_num_threads(), torch.get_default_dtype()
    experiment = Experiment(compose_config(f"agent={agent}", "world='5'", "eval.episodes=2", "threads=1",
                                           "world.max_steps=5", "planner.playouts=4", "planner.precision=fp32"), tmp_path)
    assert isinstance(experiment.agent, Agent)
    experiment.train_episode()
    assert torch.equal(torch.get_rng_state(), rng)
    assert (torch.get_num_threads(), torch.get_default_dtype()) == (threads, dtype)
    state = experiment.agent.random_state()
    experiment.evaluate(1)
    experiment.agent.set_random_state(state)  # what an evaluation snapshot restores
    assert all(torch.equal(a, b) for a, b in zip(*(torch.utils._pytree.tree_leaves(s) for s in
                                                    (experiment.agent.random_state(), state))))


def test_results_name_the_planner_precision_and_the_machine(tmp_path):
    from adhoc_torchrl.learning.precision import resolved_precision
    from adhoc_torchrl.machine import RECORDED_FLAGS

    results = run(compose_config("agent=random", "world='5'", "eval.episodes=2", "logger.tensorboard=false"),
                  tmp_path, progress=False)
    assert results == json.loads((tmp_path / "results.json").read_text())
    assert results["planner_precision"] == resolved_precision("auto") and results["config"]["planner"]["precision"] == "auto"
    machine = results["machine"]
    assert machine["torch"] == torch.__version__ and machine["cpu"]
    assert list(machine["cpu_flags"]) == list(RECORDED_FLAGS)
