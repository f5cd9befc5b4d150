import random

import pytest
import torch
from hypothesis import given, settings, strategies as st
from tensordict import TensorDict
from torchrl.envs.utils import check_env_specs

from adhoc_torchrl.testing import reference as ref
from adhoc_torchrl.envs.pursuit_env import PursuitEnv
from adhoc_torchrl.envs.rules import apply_moves, captured, sample_start_positions, transition


def as_lists(positions):
    return [[tuple(p) for p in world] for world in positions.tolist()]


@pytest.mark.parametrize("batch", [1, 16])
@pytest.mark.parametrize("size", [5, 10, 20])
@pytest.mark.parametrize("prey_can_stay", [False, True])
def test_check_env_specs(batch, size, prey_can_stay):
    check_env_specs(PursuitEnv(size, batch, prey_can_stay=prey_can_stay, seed=0))


@pytest.mark.parametrize("size", [3, 4, 5, 10, 20])
def test_moves_match_reference_with_order_and_prey_fixed(size, generator):
    batch = 2000
    positions = sample_start_positions(batch, size, generator)
    moves = torch.randint(5, (batch, 5), generator=generator)
    order = torch.rand(batch, 5, generator=generator).argsort(-1)
    got = as_lists(apply_moves(positions, moves, order, size))
    for world, m, o, result in zip(as_lists(positions), moves.tolist(), order.tolist(), got):
        assert result == ref.apply_moves(world, m, o, size)


@pytest.mark.parametrize("batch, size", [(37, 5), (300, 50)])
def test_start_states_drawn_a_block_at_a_time_are_the_ones_one_draw_gives(batch, size, monkeypatch):
    from adhoc_torchrl.envs import rules

    whole_generator, blocks_generator = (torch.Generator().manual_seed(4) for _ in range(2))
    whole = sample_start_positions(batch, size, whole_generator)
    monkeypatch.setattr(rules, "SAMPLER_FLOATS", 3 * size * size + 1)  # three worlds a block
    blocks = sample_start_positions(batch, size, blocks_generator)
    assert torch.equal(whole, blocks)
    assert torch.equal(whole_generator.get_state(), blocks_generator.get_state())  # later draws are the same too


def test_start_states_distinct_and_uniform(generator):
    size, batch = 4, 40000
    positions = sample_start_positions(batch, size, generator)
    flat = positions[..., 0] * size + positions[..., 1]
    assert (flat.sort(-1).values.diff(dim=-1) > 0).all()
    counts = torch.bincount(flat[:, 0], minlength=size * size).float()  # the prey's cell
    expected = batch / size**2
    assert ((counts - expected).abs() < 5 * expected**0.5).all()


@pytest.mark.parametrize("prey_can_stay", [False, True])
def test_prey_moves_uniformly(prey_can_stay, generator):
    # Prey alone in the middle of a 9x9 world, predators far away and idle-blocked.
    batch, size = 20000, 9
    positions = torch.tensor([[4, 4], [0, 0], [0, 8], [8, 0], [8, 8]]).expand(batch, 5, 2)
    still = torch.zeros(batch, 4, dtype=torch.long)  # predators try "up" into free cells; irrelevant to the prey
    nxt, _ = transition(positions, still, size, generator, prey_can_stay)
    offsets = (nxt[:, 0] - positions[:, 0]).tolist()
    outcomes = [(0, 1), (0, -1), (-1, 0), (1, 0)] + ([(0, 0)] if prey_can_stay else [])
    counts = {o: 0 for o in outcomes}
    for o in offsets:
        counts[tuple(o)] += 1  # a KeyError here would be an impossible move
    expected = batch / len(outcomes)
    assert all(abs(c - expected) < 5 * expected**0.5 for c in counts.values())


def test_contested_cell_won_by_either_with_equal_chance(generator):
    # Predators 0 and 1 both step into (2, 2); the prey is far away.
    batch, size = 20000, 7
    positions = torch.tensor([[5, 5], [1, 2], [3, 2], [0, 6], [6, 0]]).expand(batch, 5, 2)
    actions = torch.tensor([3, 2, 0, 0]).expand(batch, 4)  # right, left, up, up
    nxt, _ = transition(positions, actions, size, generator)
    first = (nxt[:, 1] == torch.tensor([2, 2])).all(-1)
    second = (nxt[:, 2] == torch.tensor([2, 2])).all(-1)
    assert not (first & second).any() and (first | second).all()
    assert abs(first.float().mean().item() - 0.5) < 0.02


def test_follow_into_vacated_cell_depends_on_order():
    # Predator 1 steps into predator 0's cell while predator 0 moves away.
    positions = torch.tensor([[[5, 5], [2, 2], [1, 2], [0, 6], [6, 0]]]).repeat(2, 1, 1)
    moves = torch.tensor([[4, 3, 3, 0, 0]]).repeat(2, 1)  # prey stays; 0 and 1 go right
    order = torch.tensor([[1, 2, 0, 3, 4], [2, 1, 0, 3, 4]])  # 0 first, then 1 first
    nxt = apply_moves(positions, moves, order, 7)
    assert nxt[0, 1].tolist() == [3, 2] and nxt[0, 2].tolist() == [2, 2]
    assert nxt[1, 1].tolist() == [3, 2] and nxt[1, 2].tolist() == [1, 2]


def test_capture_rule_on_hand_made_states():
    size = 5
    around = [[2, 3], [2, 1], [1, 2], [3, 2]]
    full = torch.tensor([[[2, 2], *around]])
    assert captured(full, size).tolist() == [True]
    three = torch.tensor([[[2, 2], *around[:3], [0, 0]]])
    assert captured(three, size).tolist() == [False]
    wrapped = torch.tensor([[[0, 0], [0, 1], [0, 4], [4, 0], [1, 0]]])  # neighbours across the edges
    assert captured(wrapped, size).tolist() == [True]


@settings(max_examples=25, deadline=None)
@given(
    size=st.integers(3, 12),
    batch=st.integers(1, 8),
    seed=st.integers(0, 2**31 - 1),
    prey_can_stay=st.booleans(),
    max_steps=st.integers(1, 30),
)
def test_rollout_invariants(size, batch, seed, prey_can_stay, max_steps):
    env = PursuitEnv(size, batch, max_steps=max_steps, prey_can_stay=prey_can_stay, seed=seed)
    td = env.rollout(max_steps + 5, break_when_any_done=False, auto_reset=True)
    nxt = td["next"]
    positions = nxt["positions"].reshape(-1, 5, 2)
    assert ((positions >= 0) & (positions < size)).all()
    flat = positions[..., 0] * size + positions[..., 1]
    assert (flat.sort(-1).values.diff(dim=-1) > 0).all(), "two entities share a cell"
    terminated = nxt["terminated"].reshape(-1)
    truncated = nxt["truncated"].reshape(-1)
    expected_capture = torch.tensor([ref.is_capture(world, size) for world in as_lists(positions)])
    assert torch.equal(terminated, expected_capture)
    reward = nxt["reward"].reshape(-1)
    assert torch.equal(reward, torch.where(terminated, 0.0, -1.0))
    steps = nxt["step_count"].reshape(-1)
    assert torch.equal(truncated, (steps >= max_steps) & ~terminated)
    assert not (terminated & truncated).any()
    assert torch.equal(nxt["done"].reshape(-1), terminated | truncated)


def test_capped_episode_is_truncated_not_terminated():
    env = PursuitEnv(20, 4, max_steps=3, seed=0)
    td = env.rollout(3, break_when_any_done=False)
    assert td["next", "truncated"][:, -1].all() and not td["next", "terminated"].any()


def rollout_with_seed(seed):
    torch.manual_seed(0)  # the random actions of a policy-less rollout come from torch's global stream
    return PursuitEnv(10, 8, seed=seed).rollout(30, break_when_any_done=False)


def test_same_seed_same_rollout_different_seed_different():
    a, b, c = rollout_with_seed(3), rollout_with_seed(3), rollout_with_seed(4)
    assert torch.equal(a["next", "positions"], b["next", "positions"])
    assert not torch.equal(a["positions"][:, 0], c["positions"][:, 0])


def test_partial_reset_only_touches_flagged_worlds():
    env = PursuitEnv(10, 6, seed=0)
    td = env.reset()
    td["agents", "action"] = torch.zeros(6, 4, dtype=torch.long)
    td = env.step_mdp(env.step(td))
    before = td["positions"].clone()
    reset = torch.tensor([True, False, True, False, False, False]).unsqueeze(-1)
    out = env.reset(td.set("_reset", reset), set_state=False)
    keep = ~reset.squeeze(-1)
    assert torch.equal(out["positions"][keep], before[keep])
    assert (out["step_count"][reset.squeeze(-1)] == 0).all()
    assert not torch.equal(out["positions"][~keep], before[~keep])


def test_reset_to_given_state():
    env = PursuitEnv(5, 2, seed=0)
    start = sample_start_positions(2, 5, torch.Generator().manual_seed(9))
    out = env.reset(TensorDict(positions=start, batch_size=[2]), set_state=True)
    assert torch.equal(out["positions"], start)
    with pytest.raises(ValueError, match="start positions"):
        env.reset(TensorDict(positions=start + 5, batch_size=[2]), set_state=True)


@pytest.mark.parametrize("bad", [2, 0, -1, 2.5, True])
def test_bad_size_is_a_clear_error(bad):
    with pytest.raises(ValueError, match="world size .* must be an integer >= 3"):
        PursuitEnv(bad, 1)


def test_reference_step_agrees_statistically(generator):
    # Full transitions (random order and prey) give the same outcome frequencies as the reference.
    size, batch = 5, 20000
    start = [(2, 2), (2, 0), (1, 2), (4, 2), (0, 0)]  # prey; predators around
    actions = [0, 3, 0, 2]
    nxt, _ = transition(torch.tensor([start]).expand(batch, 5, 2), torch.tensor([actions]).expand(batch, 4), size, generator)
    ours: dict = {}
    for w in as_lists(nxt):
        ours[tuple(w)] = ours.get(tuple(w), 0) + 1
    rng, theirs = random.Random(0), {}
    for _ in range(batch):
        w, _ = ref.step(start, actions, size, rng)
        theirs[tuple(w)] = theirs.get(tuple(w), 0) + 1
    assert set(ours) == set(theirs)
    for outcome, count in theirs.items():
        assert abs(ours[outcome] - count) < 6 * (count + 1) ** 0.5
