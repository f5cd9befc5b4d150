import pytest
import torch
from tensordict import TensorDict

from adhoc_torchrl import AdHocEnv
from adhoc_torchrl.planning.policy import MCTSPolicy, PlannerConfig
from adhoc_torchrl.planning.simulators import (
    PursuitSimulator,
    learned_simulator,
    plastic_nn_simulator,
    plastic_simulator,
)
from adhoc_torchrl.envs.teams import greedy
from adhoc_torchrl.envs.rules import captured, sample_start_positions, transition


def _gen(seed: int) -> torch.Generator:
    return torch.Generator().manual_seed(seed)


def test_plastic_simulator_is_the_team_then_the_rules():
    positions = sample_start_positions(64, 5, _gen(0))
    actions = torch.randint(4, (64,), generator=_gen(1))
    nxt, reward, terminated = plastic_simulator(greedy, 5).step(positions, actions, _gen(2))
    g = _gen(2)
    joint = torch.cat((actions.view(-1, 1), greedy(positions, 5, g)[:, 1:]), dim=-1)
    expected, capture = transition(positions, joint, 5, g)
    assert torch.equal(nxt, expected) and torch.equal(terminated, capture)
    assert torch.equal(reward, capture.float() - 1.0)


class _StubTeammates:
    """Stands in for a ``TeammateModel``: every teammate plays STAY-free 'left'."""

    def sample_actions(self, positions, generator=None):
        return torch.full((positions.shape[0], 3), 2, dtype=torch.long)


class _StubWorld:
    """Stands in for a ``WorldModel``: nothing moves; 'captured' where predator 0 went right."""

    def sample_next(self, positions, joint_action, generator=None):
        return positions.clone(), joint_action[:, 0] == 3


def test_learned_adapters_compose_the_model_contracts():
    positions = sample_start_positions(4, 5, _gen(0))
    actions = torch.tensor([0, 1, 2, 3])
    nxt, reward, terminated = learned_simulator(_StubWorld(), _StubTeammates()).step(positions, actions, _gen(1))
    assert torch.equal(nxt, positions) and terminated.tolist() == [False, False, False, True]
    assert reward.tolist() == [-1.0, -1.0, -1.0, 0.0]
    sim = plastic_nn_simulator(_StubTeammates(), 5)
    nxt, _, terminated = sim.step(positions, actions, _gen(1))
    g = _gen(1)
    expected, capture = transition(positions, torch.cat((actions.view(-1, 1), torch.full((4, 3), 2)), -1), 5, g)
    assert torch.equal(nxt, expected) and torch.equal(terminated, capture)
    assert isinstance(sim, PursuitSimulator)


def test_policy_in_an_env_rollout():
    env = AdHocEnv("greedy", size=5, batch_size=3, seed=0, max_steps=6)
    policy = MCTSPolicy(plastic_simulator(greedy, 5), PlannerConfig(playouts=24), seed=0)
    rollout = env.rollout(6, policy, break_when_any_done=False)
    assert rollout["action"].shape == (3, 6) and rollout["action"].dtype == torch.long
    assert ((rollout["action"] >= 0) & (rollout["action"] < 4)).all()
    assert rollout["root_visits"].shape == (3, 6, 4) and rollout["root_values"].shape == (3, 6, 4)
    assert rollout["root_visits"].sum(-1).eq(24).all()
    assert (rollout["root_values"] <= 0).all()


def test_same_seed_same_actions():
    def play(seed):
        env = AdHocEnv("greedy", size=5, batch_size=2, seed=1, max_steps=5)
        policy = MCTSPolicy(plastic_simulator(greedy, 5), PlannerConfig(playouts=20), seed=seed)
        return env.rollout(5, policy, break_when_any_done=False)

    first, again, other = play(3), play(3), play(4)
    assert torch.equal(first["action"], again["action"])
    assert torch.equal(first["root_values"], again["root_values"])
    assert not torch.equal(first["root_values"], other["root_values"])


def test_terminated_rows_are_not_searched():
    positions = sample_start_positions(2, 5, _gen(0))
    positions[1] = torch.tensor([[2, 2], [2, 3], [2, 1], [1, 2], [3, 2]])  # a capture
    assert captured(positions, 5).tolist() == [False, True]
    td = TensorDict(positions=positions, terminated=torch.tensor([[False], [True]]), batch_size=[2])
    out = MCTSPolicy(plastic_simulator(greedy, 5), PlannerConfig(playouts=16), seed=0)(td)
    assert out["root_visits"][1].sum() == 0 and int(out["action"][1]) == 0
    assert out["root_visits"][0].sum() == 16


def test_single_state_uses_root_parallelism():
    td = TensorDict(positions=sample_start_positions(1, 5, _gen(0)), batch_size=[1])
    policy = MCTSPolicy(plastic_simulator(greedy, 5), PlannerConfig(playouts=64, parallel_batch=16, min_tree_playouts=8), seed=0)
    assert [policy.trees_for(b) for b in (1, 2, 16, 100)] == [8, 8, 1, 1]
    assert policy(td)["root_visits"].sum() == 64


@pytest.mark.parametrize(
    "kwargs", [dict(playouts=0), dict(depth=0), dict(c=-1.0), dict(parallel_batch=0), dict(min_tree_playouts=0), dict(rollout="greedy")]
)
def test_invalid_settings_are_refused(kwargs):
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        PlannerConfig(**kwargs)


def test_team_rollouts_need_the_teams_rollout_policy():
    with pytest.raises(ValueError, match="planner.rollout='team' needs the team's rollout policy"):
        MCTSPolicy(plastic_simulator(greedy, 5), PlannerConfig(rollout="team"))
