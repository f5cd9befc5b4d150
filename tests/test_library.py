"""agent=mcts_library: its belief, its spawn rule, recognising a team met before, its
checkpoint, and that until it refuses an episode it learns and plays exactly as mcts."""
from __future__ import annotations

import math

import pytest
import torch

from adhoc_torchrl.cli import preflight
from adhoc_torchrl.experiment.config import ConfigError, compose_config
from adhoc_torchrl.experiment.protocol import Experiment
from adhoc_torchrl.learning.buffer import rollout_transitions
from adhoc_torchrl.learning.config import LearnerConfig, LibraryConfig
from adhoc_torchrl.learning.library import TeammateLibrary, floored, updated_belief
from adhoc_torchrl.learning.teammate_model import TeammateModel
from adhoc_torchrl.testing.play import random_play

SIZE = 5


def test_floored_lifts_low_weights_to_the_floor_and_keeps_the_rest_in_proportion():
    belief = floored(torch.tensor([1e-6, 0.3, 0.6]), 0.1)
    assert belief.sum().item() == pytest.approx(1.0)
    assert belief[0].item() == pytest.approx(0.1)
    assert (belief[1] / belief[2]).item() == pytest.approx(0.5)
    # lifting one weight can push another under the floor: both end there
    assert floored(torch.tensor([1e-6, 0.05, 0.95]), 0.1).tolist() == pytest.approx([0.1, 0.1, 0.8])


@pytest.mark.parametrize(
    "rule, expected",
    [
        (LibraryConfig(belief="bayes", floor=0.01), 0.9 * 0.5 / (0.9 * 0.5 + 0.1 * 0.5)),
        (LibraryConfig(belief="polynomial", eta=0.2, floor=0.01), (0.98 * 0.9) / (0.98 * 0.9 + 0.82 * 0.9)),
    ],
)
def test_one_episode_of_belief_by_hand(rule, expected):
    # two models, two steps: model 0 gives the observed joint actions 0.9 then 0.5, model 1 gives 0.1 then 0.5
    joint_ll = torch.tensor([[0.9, 0.5], [0.1, 0.5]]).log()
    belief = updated_belief(torch.tensor([0.5, 0.5]), joint_ll, rule)
    assert belief[0].item() == pytest.approx(expected)
    assert belief.sum().item() == pytest.approx(1.0)


def episodes(team: str, count: int, seed: int) -> list:
    """``count`` episodes of a random ad hoc agent with ``team``, each as its transitions."""
    rollout = random_play(team, SIZE, count, seed, max_steps=60)
    return [rollout_transitions(rollout[i]) for i in range(count)]


def library(seed: int = 0) -> TeammateLibrary:
    config = LearnerConfig()
    torch.manual_seed(seed)
    return TeammateLibrary(TeammateModel(SIZE), torch.Generator().manual_seed(seed), config, LibraryConfig(), "fp32",
                           torch.Generator().manual_seed(seed + 1))


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_new_team_spawns_one_model_and_a_team_met_before_is_recognised(seed):
    lib = library(seed)
    greedy = [lib.observe(e) for e in episodes("greedy", 25, seed)]
    assert all(m["library/spawned"] == 0 for m in greedy) and len(lib.entries) == 1

    aware = [lib.observe(e) for e in episodes("aware", 10, seed + 100)]
    spawns = [i for i, m in enumerate(aware) if m["library/spawned"]]
    # the first patience episodes are refused by the greedy team's model, then one model is spawned for them
    assert spawns == [LibraryConfig().patience - 1], [round(m["library/explained"], 2) for m in aware]
    assert aware[-1]["library/belief_1"] > 0.9 and aware[-1]["library/current"] == 1

    back = [lib.observe(e) for e in episodes("greedy", 5, seed + 200)]
    assert len(lib.entries) == 2 and not any(m["library/spawned"] for m in back)
    assert all(m["library/belief_0"] > 0.9 for m in back[1:]) and back[0]["library/owner"] == 0


@pytest.mark.slow
def test_one_odd_episode_spawns_nothing_and_teaches_no_model():
    lib = library()
    for e in episodes("greedy", 25, 0):
        lib.observe(e)
    weights = [p.clone() for p in lib.entries[0].model.parameters()]
    odd, *rest = episodes("aware", 1, 7) + episodes("greedy", 3, 8)
    held = lib.observe(odd)
    assert held["library/owner"] == -1 and "loss/teammate" not in held
    assert [lib.observe(e)["library/owner"] for e in rest] == [0, 0, 0]
    assert len(lib.entries) == 1 and lib.entries[0].episodes == 28 and not lib.unexplained
    assert any(not torch.equal(a, b) for a, b in zip(weights, lib.entries[0].model.parameters()))


@pytest.mark.slow
def test_a_saved_library_continues_exactly(tmp_path):
    greedy, aware = episodes("greedy", 25, 0), episodes("aware", 4, 100)
    straight = library()
    for e in greedy + aware[:1]:
        straight.observe(e)
    assert len(straight.unexplained) == 1  # saved with an episode held, before the spawn
    torch.save(straight.state_dict(), tmp_path / "library.pt")
    resumed = library(seed=5)  # other initial weights and streams: all of it comes from the file
    resumed.load_state_dict(torch.load(tmp_path / "library.pt", weights_only=False))
    for e in aware[1:]:
        assert resumed.observe(e) == straight.observe(e)
    assert len(resumed.entries) == 2
    for a, b in zip(resumed.entries, straight.entries):
        assert all(torch.equal(p, q) for p, q in zip(a.model.parameters(), b.model.parameters()))


@pytest.mark.slow
def test_until_it_refuses_an_episode_the_library_agent_is_mcts(tmp_path):
    small = ("world='5'", "eval.episodes=6", "world.max_steps=30", "planner.playouts=32", "train.evaluate_after=[4]",
             "logger.tensorboard=false")
    runs = {}
    for agent in ("mcts", "mcts_library"):
        experiment = Experiment(compose_config(f"agent={agent}", *small), tmp_path / agent, progress=False)
        runs[agent] = experiment, experiment.run()
    (mcts, mcts_results), (lib, lib_results) = runs["mcts"], runs["mcts_library"]
    assert lib_results["evaluations"][0]["steps"] == mcts_results["evaluations"][0]["steps"]
    learned = [*lib.agent.library.entries[0].model.parameters(), *lib.agent.learner.world_model.parameters()]
    expected = [*mcts.agent.learner.teammate_model.parameters(), *mcts.agent.learner.world_model.parameters()]
    assert all(torch.equal(a, b) for a, b in zip(learned, expected))
    assert not math.isclose(lib_results["evaluations"][0]["mean"], 30.0)  # it captured: the run was not vacuous


def test_a_bad_library_setting_is_one_line(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ConfigError, match="agent.patience=0 is invalid: must be an integer >= 1") as error:
        preflight(["agent=mcts_library", "agent.patience=0"])
    assert "\n" not in str(error.value) and not any(tmp_path.iterdir())
