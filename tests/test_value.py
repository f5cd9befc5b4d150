"""The learned leaf value (``planner.value_weight``): its targets, its data, what it learns,
and the agents that plan with it."""
import io

import pytest
import torch
from tensordict import TensorDict

from adhoc_torchrl.envs.adhoc_env import AdHocEnv
from adhoc_torchrl.experiment.config import compose_config
from adhoc_torchrl.experiment.protocol import Experiment
from adhoc_torchrl.learning.buffer import rollout_transitions
from adhoc_torchrl.learning.value import ValueLearner, episodes_of, steps_to_end, value_targets

FAST = ("world='5'", "eval.episodes=4", "planner.playouts=8", "world.max_steps=20", "train.evaluate_after=[1,2]",
        "logger.tensorboard=false")


def _episode(length: int, captured: bool) -> TensorDict:
    terminated = torch.zeros(length, 1, dtype=torch.bool)
    terminated[-1] = captured
    done = torch.zeros(length, 1, dtype=torch.bool)
    done[-1] = True
    return TensorDict(positions=torch.arange(length).view(-1, 1, 1).expand(length, 5, 2).clone(),
                      next=TensorDict(terminated=terminated, done=done, batch_size=[length]), batch_size=[length])


def test_targets_of_a_capture_and_of_a_cut_off_episode():
    steps = torch.arange(1, 7)
    # captured on the 4th step from here: three -1 steps, then 0, whatever the horizon beyond
    target, known = value_targets(torch.full((6,), 4), torch.ones(6, dtype=torch.bool), steps)
    assert target.tolist() == [-1, -2, -3, -3, -3, -3] and known.all()
    # cut off after 3 more steps without a capture: -1 per step up to there, unknown beyond
    target, known = value_targets(torch.full((6,), 3), torch.zeros(6, dtype=torch.bool), steps)
    assert target[:3].tolist() == [-1, -2, -3] and known.tolist() == [True] * 3 + [False] * 3


def test_steps_to_end_and_the_episodes_of_a_buffer():
    first, second = _episode(3, captured=True), _episode(2, captured=False)
    data = steps_to_end(first)
    assert data["to_go"].tolist() == [3, 2, 1] and data["captured"].all()
    assert not steps_to_end(second)["captured"].any()
    unfinished = _episode(4, captured=False)
    unfinished["next", "done"][-1] = False
    split = episodes_of(torch.cat([first, second, unfinished]))
    assert [e.shape[0] for e in split] == [3, 2]
    assert torch.equal(split[1]["positions"], second["positions"])


def _approach(length: int, shift: torch.Tensor) -> TensorDict:
    """An episode in which predator 0 closes in on the prey along a row, one cell a step,
    and captures on reaching it: its distance to the prey is the steps to the end. The
    other predators stand still; the whole picture sits ``shift`` cells along the torus."""
    offsets = torch.tensor([[0, 0], [0, 0], [0, 4], [5, 5], [4, 0]])  # prey, then predators 0..3
    positions = offsets.expand(length, 5, 2).clone()
    positions[:, 1, 0] = torch.arange(length, 0, -1)
    episode = _episode(length, captured=True)
    episode["positions"] = (positions + shift) % 10
    return episode


def test_the_value_learns_what_the_state_says_of_the_next_steps():
    # The return of the next h steps is -min(h, distance - 1) here; a value that reads the
    # state gets it nearly right, one blind to it (the mean return for each h) cannot,
    # and a value that missed the torus's symmetry would not carry over to new shifts.
    generator = torch.Generator().manual_seed(0)
    def episodes(count):
        return [_approach(int(torch.randint(1, 9, (), generator=generator)), torch.randint(0, 10, (2,), generator=generator))
                for _ in range(count)]
    learner = ValueLearner(10, hidden=64, horizon=10, lr=1e-3, batch_size=64, capacity=10_000, seed=0)
    for episode in episodes(300):
        learner.learn(episode)
    held_out = torch.cat([steps_to_end(e) for e in episodes(100)])
    steps = torch.randint(1, 11, (held_out.shape[0],), generator=generator)
    target, known = value_targets(held_out["to_go"], held_out["captured"], steps)
    with torch.no_grad():
        error = (learner.model.leaf_value(held_out["positions"], steps) - target).square().mean()
    blind = torch.stack([target[steps == h].mean() for h in range(1, 11)])[steps - 1]
    assert known.all() and error < 0.1 * (blind - target).square().mean(), (error, (blind - target).square().mean())


def _greedy_episodes(count: int, seed: int) -> list[TensorDict]:
    """Episodes of the greedy team with a random predator 0 on 10x10, capped at 60 steps."""
    env = AdHocEnv("greedy", size=10, max_steps=60, seed=seed)
    return [rollout_transitions(env.rollout(60, break_when_any_done=True)) for _ in range(count)]


def test_same_seed_same_value_and_its_state_round_trips():
    episodes = _greedy_episodes(3, seed=4)
    a, b = (ValueLearner(10, 16, 10, 1e-3, 32, 1000, seed=7) for _ in range(2))
    for episode in episodes[:2]:
        a.learn(episode), b.learn(episode)
    saved = io.BytesIO()
    torch.save(a.state_dict(), saved)  # as a checkpoint does: no tensor shared with a
    saved.seek(0)
    c = ValueLearner(10, 16, 10, 1e-3, 32, 1000, seed=8)
    c.load_state_dict(torch.load(saved, weights_only=False))
    losses = [learner.learn(episodes[2])["loss/value"] for learner in (a, b, c)]
    assert losses[0] == losses[1] == losses[2], losses
    assert all(torch.equal(p, q) for p, q in zip(a.model.parameters(), c.model.parameters()))


def test_an_mcts_run_with_a_leaf_value_learns_it_and_resumes(tmp_path):
    results = Experiment(compose_config("agent=mcts", "planner.value_weight=1", *FAST), tmp_path / "run").run()
    assert results["trained_episodes"] == 2 and len(results["evaluations"]) == 2
    agent = Experiment(compose_config("agent=mcts", "planner.value_weight=1", *FAST), tmp_path / "other").agent
    state = torch.load(tmp_path / "run" / "checkpoint.pt", weights_only=False)["agent"]
    assert len(agent.value.buffer) == 0
    agent.load_state_dict(state)
    assert len(agent.value.buffer) == state["learner"]["transitions"].shape[0]
    # a run that learned no value cannot go on as one that plans with it
    with pytest.raises(ValueError, match="learned no value"):
        agent.load_state_dict({k: v for k, v in state.items() if k != "value"})


def test_plastic_with_a_leaf_value_weight_rolls_out(tmp_path, caplog):
    caplog.set_level("INFO")
    experiment = Experiment(compose_config("agent=plastic", "planner=lean", "planner.value_weight=0.5", *FAST), tmp_path)
    assert experiment.agent.policy.leaf_value is None and experiment.agent.policy.rollout_policy is not None
    assert "plastic learns nothing, so its playouts roll out only (planner.rollout=team)" in caplog.text
