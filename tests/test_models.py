import math

import pytest
import torch

from adhoc_torchrl.testing import reference as ref

from adhoc_torchrl.learning.buffer import rollout_transitions
from adhoc_torchrl.learning.learner import LearnerConfig, OnlineLearner
from adhoc_torchrl.learning.conflicts import any_clash, clashes, resolve_conflicts
from adhoc_torchrl.learning.teammate_model import TeammateModel
from adhoc_torchrl.learning.features import egocentric_world_inputs
from adhoc_torchrl.learning.networks import EntityMLP
from adhoc_torchrl.learning.world_models import WorldModel, make_world_model
from adhoc_torchrl.testing.play import random_play
from adhoc_torchrl.envs.torus import deltas, manhattan, torus_tables
from adhoc_torchrl.envs.rules import sample_start_positions

torch.set_num_threads(1)


def random_states(batch, size, seed):
    generator = torch.Generator().manual_seed(seed)
    return sample_start_positions(batch, size, generator), torch.randint(4, (batch, 4), generator=generator)


def train(learner, data, epochs, world=True, teammate=False):
    learner.buffer.extend(data)
    for _ in range(epochs):
        for batch in learner.buffer:
            losses = {}
            if world:
                losses.update(learner.world_loss(batch))
            if teammate:
                losses.update(learner.teammate_loss(batch))
            learner.optimizer.zero_grad()
            sum(losses.values()).backward()
            learner.optimizer.step()


def reference_captures(positions, size):
    """[n] bool: the capture test of ``reference.is_capture`` on each state."""
    return torch.tensor([ref.is_capture([tuple(cell) for cell in state], size) for state in positions.tolist()])


def free_predators(data, size):
    """[n, 4]: the predator's target cell is empty and no other entity can enter it this step."""
    positions = data["positions"]
    targets = torch.remainder(positions[:, 1:] + deltas()[data["joint_action"]], size)  # [n, 4, 2]
    shared = (targets.unsqueeze(1) == targets.unsqueeze(2)).all(-1).sum(-1) > 1
    reachable_by_prey = manhattan(targets, positions[:, :1], size) <= 1
    occupied = (targets.unsqueeze(2) == positions.unsqueeze(1)).all(-1).any(-1)  # [n, 4]
    return ~(occupied | shared | reachable_by_prey)


# ---- the contract the planner relies on -------------------------------------------------


def test_teammate_contract():
    model = TeammateModel(6)
    positions, _ = random_states(300, 6, 0)
    probs = model.action_probs(positions)
    assert probs.shape == (300, 3, 4) and not probs.requires_grad
    assert torch.allclose(probs.sum(-1), torch.ones(300, 3))
    first = model.sample_actions(positions, torch.Generator().manual_seed(5))
    again = model.sample_actions(positions, torch.Generator().manual_seed(5))
    assert first.shape == (300, 3) and first.dtype == torch.long and torch.equal(first, again)


def test_sampled_teammate_actions_follow_the_probabilities():
    model = TeammateModel(6)
    positions, _ = random_states(1, 6, 1)
    many = positions.expand(20_000, 5, 2)
    counts = torch.bincount(model.sample_actions(many, torch.Generator().manual_seed(0))[:, 0], minlength=4)
    assert torch.allclose(counts / 20_000, model.action_probs(positions)[0, 0], atol=0.015)


@pytest.mark.parametrize("kind", ["mse", "categorical"])
def test_world_contract_gives_valid_states(kind):
    model = make_world_model(kind, 5)  # untrained: its raw proposals clash often
    positions, joint = random_states(2000, 5, 2)
    next_positions, captured = model.sample_next(positions, joint, torch.Generator().manual_seed(0))
    assert next_positions.shape == (2000, 5, 2) and next_positions.dtype == torch.long
    assert captured.shape == (2000,) and captured.dtype == torch.bool
    assert ((next_positions >= 0) & (next_positions < 5)).all()
    assert not clashes(torus_tables(5).ids(next_positions)).any()
    step = (next_positions - positions).remainder(5)
    assert ((step == 0) | (step == 1) | (step == 4)).all() and ((step != 0).sum(-1) <= 1).all()
    again, _ = model.sample_next(positions, joint, torch.Generator().manual_seed(0))
    assert torch.equal(next_positions, again)


def test_bad_shapes_are_named():
    model = WorldModel(5)
    positions, joint = random_states(4, 5, 3)
    with pytest.raises(ValueError, match=r"joint_action of shape \(4, 3\)"):
        model.sample_next(positions, joint[:, :3])
    with pytest.raises(ValueError, match=r"positions of shape \(4, 10\)"):
        TeammateModel(5).action_probs(positions.view(4, 10))
    with pytest.raises(ValueError, match="world model 'gaussian' is unknown"):
        make_world_model("gaussian", 5)


def test_conflicts_are_sent_back_until_none_remain():
    ids = torus_tables(5).ids
    positions = ids(torch.tensor([[[0, 0], [1, 0], [2, 0], [4, 4], [3, 3]]]))
    # entity 1 moves onto 2's cell, 2 onto 0's: 0 stays, so 2 goes back, then 1 must too
    proposed = ids(torch.tensor([[[0, 0], [2, 0], [0, 0], [4, 3], [3, 3]]]))
    fixed, repaired = resolve_conflicts(positions, proposed)
    expected = ids(torch.tensor([[[0, 0], [1, 0], [2, 0], [4, 3], [3, 3]]]))
    assert torch.equal(fixed, expected) and repaired.tolist() == [True]
    untouched, repaired = resolve_conflicts(positions, positions)
    assert torch.equal(untouched, positions) and repaired.tolist() == [False]


def test_any_clash_is_whether_some_entity_clashes():
    # cells from 6 ids: most worlds have a shared cell, some none; leading dims as the redraws have
    cells = torch.randint(6, (8, 300, 5), generator=torch.Generator().manual_seed(0))
    expected = clashes(cells).any(-1)
    assert 0 < int(expected.sum()) < expected.numel()
    assert torch.equal(any_clash(cells), expected)
    one_pair = torch.tensor([[0, 1, 2, 3, 4], [0, 1, 2, 3, 0], [9, 1, 2, 1, 4]])
    assert any_clash(one_pair).tolist() == [False, True, True]


# ---- learning ----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def greedy_10x10():
    """Short random-play episodes on 10x10 (spread-out states): train and held-out sets."""
    train = rollout_transitions(random_play("greedy", 10, 200, seed=1, max_steps=20))
    held = rollout_transitions(random_play("greedy", 10, 60, seed=2, max_steps=20))
    return train, held


def best_constant_capture_loss(truth: torch.Tensor, pos_weight: float) -> float:
    """The weighted BCE of the best input-blind capture head: one probability q for
    every state, q = w n1 / (w n1 + n0) for n1 captures and n0 others."""
    n1, n0 = truth.sum().item(), (~truth).sum().item()
    q = pos_weight * n1 / (pos_weight * n1 + n0)
    return -(pos_weight * n1 * math.log(q) + n0 * math.log(1 - q)) / (n1 + n0)


@pytest.mark.slow
@pytest.mark.parametrize("kind, factor", [("mse", 4.0), ("categorical", 2.0)])
def test_world_model_fits_a_small_data_set(greedy_10x10, kind, factor):
    data = greedy_10x10[0][:256]
    learner = OnlineLearner(10, LearnerConfig(world_model=kind, batch_size=64), seed=0)
    before = learner.world_loss(data)
    train(learner, data, epochs=60)
    after = learner.world_loss(data)
    for key in before.keys() - {"loss_capture"}:
        assert after[key] < before[key] / factor, (key, before[key].item(), after[key].item())
    # The capture part against what a constant head can do: the set holds one capture
    # in 256, so "never a capture" is right 255 times and the best constant head's
    # loss is 0.37 (about half the untrained 0.7-1.0). Measured after fitting, seeds
    # 0-3: 0.009-0.015 (mse), 0.005-0.007 (categorical), and every verdict right.
    truth = reference_captures(data["next", "positions"], 10)
    assert truth.any() and torch.equal(truth, data["next", "terminated"].reshape(-1))
    constant = best_constant_capture_loss(truth, learner.config.capture_weight)
    assert after["loss_capture"] < constant / 10, (after["loss_capture"].item(), constant)
    assert torch.equal(learner.world_model.capture_head.captured(data["next", "positions"]), truth)


@pytest.mark.slow
def test_teammate_model_fits_a_small_data_set(greedy_10x10):
    data = greedy_10x10[0][:256]
    learner = OnlineLearner(10, seed=0)
    before = learner.teammate_loss(data)["loss_teammate"]
    train(learner, data, epochs=60, world=False, teammate=True)
    assert learner.teammate_loss(data)["loss_teammate"] < before / 3


@pytest.mark.parametrize("kind", ["mse", "categorical"])
@pytest.mark.parametrize("inputs", ["relative", "egocentric"])
def test_offset_inputs_see_every_shift_of_a_state_alike(kind, inputs):
    """The torus's dynamics do not depend on where the entities stand: a model reading
    offsets between them gives the same output for every shift of a state (across the
    seam too), one reading the coordinates does not."""
    states, joint = random_states(200, 10, seed=5)
    shifted = torch.remainder(states + torch.tensor([3, 7]), 10)
    torch.manual_seed(0)
    offsets, absolute = make_world_model(kind, 10, inputs=inputs), make_world_model(kind, 10)
    assert torch.equal(offsets.raw_output(states, joint), offsets.raw_output(shifted, joint))
    assert not torch.allclose(absolute.raw_output(states, joint), absolute.raw_output(shifted, joint))
    width = {"relative": (200, 24), "egocentric": (200, 5, 24)}[inputs]
    assert offsets.network_inputs(states, joint).shape == width
    assert absolute.network_inputs(states, joint).shape == (200, 26)
    with pytest.raises(ValueError, match="inputs='polar' is invalid: choose one of absolute, relative, egocentric"):
        make_world_model(kind, 10, inputs="polar")


def test_egocentric_rows_are_each_entitys_own_view():
    """Row by row against the definition, written out per entity: offsets wrap to the
    shortest way round, the others come in index order with their own moves."""
    states, joint = random_states(50, 7, seed=8)
    rows = egocentric_world_inputs(states, joint, 7)

    def offset(a, b):  # from a to b on one axis of the 7-torus
        gap = (b - a) % 7
        return gap - 7 if gap > 3 else gap

    def one_hot(move):
        return [1.0 if move == m else 0.0 for m in range(4)]

    for b in range(50):
        s, a = states[b].tolist(), joint[b].tolist()
        prey = [offset(s[0][axis], s[1 + p][axis]) for p in range(4) for axis in (0, 1)]
        expected = [prey + [0.0] * 16]  # the prey's row reads no moves
        for p in range(4):
            others = [q for q in range(4) if q != p]
            expected.append(one_hot(a[p]) + [offset(s[1 + p][axis], s[0][axis]) for axis in (0, 1)]
                            + [offset(s[1 + p][axis], s[1 + q][axis]) for q in others for axis in (0, 1)]
                            + sum((one_hot(a[q]) for q in others), []))
        assert rows[b].tolist() == expected, b


def test_egocentric_predators_share_one_network():
    """Every predator's row goes through one network (the rules treat them alike), the
    prey's through a network of its own."""
    torch.manual_seed(0)
    model = make_world_model("mse", 10, inputs="egocentric")
    positions = torch.tensor([[[5, 5], [5, 6], [5, 4], [0, 0], [9, 9]]])
    joint = torch.tensor([[1, 0, 2, 2]])
    inputs = model.network_inputs(positions, joint)[0]
    rows = model.net(inputs)
    assert isinstance(model.net, EntityMLP)
    assert torch.equal(model.net.predator(inputs[1:]), rows[1:]) and torch.equal(model.net.prey(inputs[:1]), rows[:1])
    assert not torch.equal(model.net.prey(inputs[1:]), rows[1:])


@pytest.mark.parametrize("kind", ["mse", "categorical"])
def test_the_preys_network_can_be_smaller(kind):
    """``prey_hidden`` sizes the prey's network alone, and only where it has one."""
    model = make_world_model(kind, 10, inputs="egocentric", prey_hidden=16)
    widths = lambda net: [layer.out_features for layer in net.modules() if isinstance(layer, torch.nn.Linear)]  # noqa: E731
    outputs = 2 if kind == "mse" else 5
    assert widths(model.net.prey) == [16, 16, outputs] and widths(model.net.predator) == [128, 128, outputs]
    states, joint = random_states(30, 10, seed=2)
    assert model.raw_output(states, joint).shape[:2] == (30, 5)
    with pytest.raises(ValueError, match="prey_hidden=16 needs inputs='egocentric'"):
        make_world_model(kind, 10, inputs="relative", prey_hidden=16)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["mse", "categorical"])
@pytest.mark.parametrize("inputs", ["absolute", "relative", "egocentric"])
def test_predators_predicted_exactly_on_held_out_collision_free_moves(greedy_10x10, kind, inputs):
    train_set, held = greedy_10x10
    learner = OnlineLearner(10, LearnerConfig(world_model=kind, world_inputs=inputs, batch_size=128), seed=0)
    train(learner, train_set, epochs=15)
    predicted, _ = learner.world_model.most_likely_next(held["positions"], held["joint_action"])
    exact = (predicted[:, 1:] == held["next", "positions"][:, 1:]).all(-1)  # [n, 4]
    free = free_predators(held, 10)
    assert free.sum() > 500
    # measured 0.85 (mse) and 0.92 (categorical) on absolute cells, 0.90 and 0.93 on the
    # offsets from the prey: telling a free target from a blocked one is learned, not yet
    # perfectly; 0.996 and 0.998 from each entity's own view, where one rule serves every predator
    floor = 0.98 if inputs == "egocentric" else 0.8
    assert exact[free].float().mean() > floor, exact[free].float().mean()


def test_categorical_prey_moves_uniformly_where_nothing_blocks_it():
    # many two-step episodes from random starts: the prey mostly roams free
    data = rollout_transitions(random_play("greedy", 10, 2000, seed=3, max_steps=2))
    learner = OnlineLearner(10, LearnerConfig(world_model="categorical", batch_size=128), seed=0)
    train(learner, data, epochs=15)
    positions, joint = random_states(4000, 10, 7)
    clear = (manhattan(positions[:, 1:], positions[:, :1], 10) > 2).all(-1)  # no predator can block the prey
    positions, joint = positions[clear], joint[clear]
    assert clear.sum() > 500
    probs = learner.world_model.displacement_probs(positions, joint)[:, 0]  # [m, 5 classes]
    uniform = torch.full((5,), 0.2)  # the prey's five moves, stay included (the default)
    # a point mass on one move (what a deterministic model says) is 0.8 away; measured 0.10-0.12
    assert (0.5 * (probs - uniform).abs().sum(-1)).mean() < 0.25
    samples, _ = learner.world_model.sample_next(positions, joint, torch.Generator().manual_seed(0))
    step = (samples[:, 0] - positions[:, 0]).remainder(10)  # [m, 2]
    code = step[:, 0] * 10 + step[:, 1]  # up (0, 1), down (0, 9), left (9, 0), right (1, 0), stay (0, 0)
    shares = torch.bincount(code, minlength=91)[[1, 9, 90, 10, 0]] / clear.sum()
    # blocked moves (greedy teammates crowd the prey) are stays too, which a model of
    # absolute cells partly learns as a base rate: over seeds 3-5 the four moves measured
    # 0.12-0.22 and "stay" 0.24-0.28; a wrong rule (a point mass, a lost move) is far off
    assert ((shares[:4] - 0.2).abs() < 0.1).all() and 0.15 < shares[4] < 0.35, shares


@pytest.mark.slow
def test_greedy_teammates_learned_on_5x5_after_a_few_dozen_episodes():
    episodes = random_play("greedy", 5, 40, seed=11)
    held = rollout_transitions(random_play("greedy", 5, 20, seed=12))
    learner = OnlineLearner(5, seed=0)
    for index in range(40):
        learner.observe(episodes[index])
    metrics = learner.evaluate(held)
    assert metrics["teammate/accuracy"] > 0.8
    assert metrics["teammate/log_likelihood"] > -0.45


def test_own_probs_are_the_teammate_network_in_predator_0s_place():
    # Swap predators 0 and 1: predator 0's own view becomes teammate 1's.
    model = TeammateModel(7)
    positions = sample_start_positions(500, 7, torch.Generator().manual_seed(0))
    swapped = positions[:, [0, 2, 1, 3, 4]]
    assert torch.allclose(model.own_probs(positions), model.action_probs(swapped)[:, 0], atol=1e-6)
    moves = model.sample_as_team(positions, torch.Generator().manual_seed(1))
    assert moves.shape == (500,) and ((moves >= 0) & (moves < 4)).all()


@pytest.mark.parametrize("slots, low, high", [("shared", 0.0, 0.5), ("per_slot", 0.95, 1.0)])
def test_only_a_per_slot_teammate_model_tells_teammates_apart(slots, low, high):
    """Teammate k always takes move k, wherever it stands: one network per slot learns
    it; one shared network sees only views, which do not say whose they are."""
    torch.manual_seed(0)
    size = 7
    model = TeammateModel(size, hidden=32, slots=slots)
    optimiser = torch.optim.Adam(model.parameters(), lr=1e-2)
    positions = sample_start_positions(2000, size, torch.Generator().manual_seed(0))
    actions = torch.tensor([0, 1, 2]).expand(2000, 3)  # [n, 3]
    for _ in range(300):
        optimiser.zero_grad()
        torch.nn.functional.cross_entropy(model.logits(positions).flatten(0, 1), actions.flatten()).backward()
        optimiser.step()
    accuracy = (model.action_probs(positions).argmax(-1) == actions).float().mean().item()
    assert low <= accuracy <= high
