import itertools
from collections import Counter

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
from adhoc_torchrl.testing import reference as ref
from adhoc_torchrl.envs.registry import make_team
from adhoc_torchrl.envs.teams import greedy
from adhoc_torchrl.envs.rules import captured, sample_start_positions


def _gen(seed: int) -> torch.Generator:
    return torch.Generator().manual_seed(seed)


def exact_outcomes(state, predator_actions, n):
    """The next-state distribution by ``reference``: the prey's five moves (0.2 each)
    times the 120 turn orders (equally likely), each applied one move at a time."""
    outcomes = Counter()
    for prey_move in range(5):
        for order in itertools.permutations(range(5)):
            outcomes[tuple(ref.apply_moves(state, [prey_move, *predator_actions], order, n))] += 1 / 600
    return outcomes


def agrees_with_reference(simulator, state, action, teammate_actions, n, batch=20_000):
    """Step ``batch`` copies of ``state``: every reward is the capture flag minus one,
    the flag is ``reference.is_capture`` of the next state, and the next states are
    distributed as ``exact_outcomes`` says (total variation under 0.02; at this batch
    its sampling spread is a few thousandths). Returns the capture share."""
    positions = torch.tensor([state]).expand(batch, 5, 2)
    actions = torch.full((batch,), action)
    nxt, reward, terminated = simulator.step(positions, actions, _gen(7))
    exact = exact_outcomes(state, [action, *teammate_actions], n)
    seen = Counter(tuple(map(tuple, row)) for row in nxt.tolist())
    assert set(seen) <= set(exact), set(seen) - set(exact)
    assert sum(abs(seen[k] / batch - exact[k]) for k in exact) / 2 < 0.02
    flags = {k: ref.is_capture(list(k), n) for k in seen}
    assert terminated.tolist() == [flags[tuple(map(tuple, row))] for row in nxt.tolist()]
    assert torch.equal(reward, torch.where(terminated, 0.0, -1.0))
    return terminated.float().mean().item()


# Capture in one on 5x5: predators 1..3 hold three sides of the prey at (2, 2), predator
# 0 steps up from (2, 0) into the fourth, (2, 1). It fails only when the prey steps down
# into (2, 1) before predator 0 moves: 0.2 x 1/2, so a capture with probability 0.9.
CAPTURE_IN_ONE = [(2, 2), (2, 0), (3, 2), (1, 2), (2, 3)]


def test_plastic_simulator_captures_in_one_as_the_rules_say():
    sim = plastic_simulator(greedy, 5)
    positions = torch.tensor([CAPTURE_IN_ONE])
    # next to the prey a greedy predator steps into it: left, right, down
    assert sim.teammates(positions, _gen(0)).tolist() == [[2, 3, 1]]
    assert [ref.greedy_action(CAPTURE_IN_ONE, i, 5, None) for i in (1, 2, 3)] == [2, 3, 1]
    share = agrees_with_reference(sim, CAPTURE_IN_ONE, 0, [2, 3, 1], 5)
    assert abs(share - 0.9) < 0.015


def test_plastic_simulator_plain_step_costs_one():
    # 7x7, every predator 6 steps from the prey: nobody can block anybody, no capture.
    state = [(3, 3), (0, 0), (6, 0), (0, 6), (6, 6)]
    sim = plastic_simulator(greedy, 7)
    # Predator 1 at (6, 0): the prey cells nearest are (4, 3) and (3, 2), 5 away; the
    # first in scan order (right, left, up, down of the prey) is (4, 3); dx = 2 <= dy = 3,
    # so y first, the short way round: up. Predator 2 at (0, 6) heads for (2, 3) and
    # predator 3 at (6, 6) for (4, 3), both 5 away, both y first the short way: down.
    assert sim.teammates(torch.tensor([state]), _gen(0)).tolist() == [[0, 1, 1]]
    batch = 5000
    nxt, reward, terminated = sim.step(torch.tensor([state]).expand(batch, 5, 2), torch.full((batch,), 3), _gen(1))
    assert reward.eq(-1.0).all() and not terminated.any()
    assert nxt[:, 1:].tolist() == [[[1, 0], [6, 1], [0, 5], [6, 5]]] * batch  # right, up, down, down
    prey = Counter(map(tuple, nxt[:, 0].tolist()))
    assert set(prey) == {(3, 4), (3, 2), (2, 3), (4, 3), (3, 3)}  # up, down, left, right, stay
    assert all(abs(count / batch - 0.2) < 0.03 for count in prey.values()), prey


@pytest.mark.parametrize("team", ["greedy", "aware"])
def test_plastic_simulator_teammates_play_the_teams_rule(team, generator):
    size = 6
    sim = plastic_simulator(make_team(team), size)
    positions = sample_start_positions(400, size, generator)
    got = sim.teammates(positions, generator)
    assert got.shape == (400, 3)
    checked = 0
    for world, actions in zip(positions.tolist(), got.tolist()):
        world = [tuple(cell) for cell in world]
        if team == "greedy":
            expected = [ref.greedy_action(world, i, size, None) for i in (1, 2, 3)]
        else:  # the batched default's path rule is the reference's "stand_in"
            dest = ref.aware_destinations(world, size)
            expected = [ref.aware_action(world, i, size, None, dest, path="stand_in") for i in (1, 2, 3)]
        for action, want in zip(actions, expected):
            if want is not None:  # None: the rule's random fallback
                assert action == want, (team, world, actions, expected)
                checked += 1
    assert checked > 0.8 * 3 * 400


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
    assert isinstance(sim, PursuitSimulator)
    # The true rules with the stub's teammates: all three step left, so predators 2
    # and 3 leave the prey's left and upper sides for free cells: never a capture.
    assert agrees_with_reference(sim, CAPTURE_IN_ONE, 0, [2, 2, 2], 5) == 0.0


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
    "kwargs", [dict(playouts=0), dict(depth=0), dict(c=-1.0), dict(parallel_batch=0), dict(min_tree_playouts=0), dict(rollout="greedy"),
     dict(rollout_epsilon=1.5), dict(rollout_epsilon=-0.1)]
)
def test_invalid_settings_are_refused(kwargs):
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        PlannerConfig(**kwargs)


def test_team_rollouts_need_the_teams_rollout_policy():
    with pytest.raises(ValueError, match="planner.rollout='team' needs the team's rollout policy"):
        MCTSPolicy(plastic_simulator(greedy, 5), PlannerConfig(rollout="team"))


def test_rollout_epsilon_needs_team_rollouts():
    with pytest.raises(ValueError, match=r"planner.rollout_epsilon=0.5 needs planner.rollout='team'"):
        MCTSPolicy(plastic_simulator(greedy, 5), PlannerConfig(rollout_epsilon=0.5))
