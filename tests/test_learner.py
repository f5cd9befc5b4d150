import math

import pytest
import torch

from adhoc_torchrl.learning.buffer import rollout_transitions
from adhoc_torchrl.learning.learner import LearnerConfig, OnlineLearner
from adhoc_torchrl.testing.play import random_play


@pytest.fixture(scope="module")
def episodes():
    return random_play("greedy", 5, 4, seed=8, max_steps=60)


def lengths(episodes):
    return [len(rollout_transitions(episodes[i])) for i in range(episodes.shape[0])]


@pytest.mark.parametrize("kind", ["mse", pytest.param("categorical", marks=pytest.mark.slow)])
def test_observe_trains_on_the_whole_buffer(episodes, kind):
    learner = OnlineLearner(5, LearnerConfig(world_model=kind, batch_size=16, epochs=2), seed=0)
    seen = 0
    for index, length in enumerate(lengths(episodes)):
        metrics = learner.observe(episodes[index])
        seen += length
        assert metrics["data/transitions"] == seen
        assert metrics["data/updates"] == 2 * math.ceil(seen / 16)
    assert {"loss/teammate", "loss/capture"} <= metrics.keys()
    assert ("loss/delta" if kind == "mse" else "loss/displacement") in metrics


def test_episode_variant_trains_on_the_last_episode_only(episodes):
    learner = OnlineLearner(5, LearnerConfig(data="episode", batch_size=16), seed=0)
    for index, length in enumerate(lengths(episodes)):
        assert learner.observe(episodes[index])["data/updates"] == math.ceil(length / 16)


def test_same_seed_same_learning(episodes):
    def run(seed):
        learner = OnlineLearner(5, seed=seed)
        return [learner.observe(episodes[i]) for i in range(2)], learner.teammate_model.net[0].weight

    (first, weights), (again, same) = run(3), run(3)
    assert first == again and torch.equal(weights, same)
    assert run(4)[0] != first


def test_metrics_are_named_and_bounded(episodes):
    learner = OnlineLearner(5, seed=0)
    learner.observe(episodes[0])
    held = rollout_transitions(episodes[1:])
    metrics = learner.evaluate(held)
    shares = {"teammate/accuracy", "world/predator_exact", "world/prey_exact", "world/repaired", "capture/accuracy"}
    assert shares <= metrics.keys() and all(0 <= metrics[key] <= 1 for key in shares)
    assert metrics["teammate/log_likelihood"] <= 0
    assert ("capture/recall" in metrics) == bool(held["next", "terminated"].any())


def step_sizes(learner: OnlineLearner, episodes, count: int) -> list[float]:
    """Adam's step size in each episode's updates, read as the updates run."""
    seen = []
    original = learner.optimizer.step

    def step(*args, **kwargs):
        seen.append(learner.optimizer.param_groups[0]["lr"])
        return original(*args, **kwargs)

    learner.optimizer.step = step
    rates = []
    for index in range(count):
        seen.clear()
        learner.observe(episodes[index])
        assert len(set(seen)) == 1
        rates.append(seen[0])
    return rates


def test_learning_rate_is_constant_unless_it_decays(episodes):
    assert step_sizes(OnlineLearner(5, LearnerConfig(lr=2e-3), seed=0), episodes, 4) == [2e-3] * 4
    decaying = step_sizes(OnlineLearner(5, LearnerConfig(lr=2e-3, lr_decay=2), seed=0), episodes, 4)
    assert decaying == pytest.approx([2e-3, 2e-3 / 1.5, 1e-3, 2e-3 / 2.5])


def test_a_restored_learner_decays_as_an_uninterrupted_one(episodes):
    config = LearnerConfig(lr_decay=1, batch_size=16)
    straight = OnlineLearner(5, config, seed=2)
    for index in range(4):
        straight.observe(episodes[index])
    first = OnlineLearner(5, config, seed=2)
    for index in range(2):
        first.observe(episodes[index])
    resumed = OnlineLearner(5, config, seed=2)
    resumed.load_state_dict(first.state_dict())
    assert step_sizes(resumed, episodes[2:], 2) == pytest.approx([1e-3 / 3, 1e-3 / 4])
    models = (resumed.world_model, resumed.teammate_model), (straight.world_model, straight.teammate_model)
    for mine, theirs in zip(*models):
        assert all(torch.equal(a, b) for a, b in zip(mine.parameters(), theirs.parameters()))


def test_learning_does_not_touch_the_global_rng(episodes):
    torch.manual_seed(0)
    expected = torch.rand(3)
    torch.manual_seed(0)
    OnlineLearner(5, seed=1).observe(episodes[0])
    assert torch.equal(torch.rand(3), expected)


@pytest.mark.parametrize(
    "kwargs, message",
    [({"data": "all"}, "data='all' is invalid"), ({"epochs": 0}, "epochs=0 is invalid"), ({"lr": -1.0}, "lr=-1.0 is invalid"),
     ({"lr_decay": -1}, "lr_decay=-1 is invalid")],
)
def test_bad_config_is_named(kwargs, message):
    with pytest.raises(ValueError, match=message):
        LearnerConfig(**kwargs)
