"""The planner's low-precision copies of the learned models (learning/precision.py)."""
import copy

import pytest
import torch

from adhoc_torchrl.envs.rules import sample_start_positions
from adhoc_torchrl.learning import precision
from adhoc_torchrl.learning.networks import mlp
from adhoc_torchrl.learning.teammate_model import TeammateModel
from adhoc_torchrl.learning.world_models import WorldModel
from adhoc_torchrl.learning.precision import LowPrecisionMLP, PlannerCopy, padded_rows, planner_models


def states(count: int, size: int = 7, seed: int = 0) -> torch.Tensor:
    return sample_start_positions(count, size, torch.Generator().manual_seed(seed))


def test_padding_keeps_the_shapes_few_and_wastes_at_most_a_quarter():
    sizes = [padded_rows(rows) for rows in range(1, 20_001)]
    assert all(padded >= rows for rows, padded in enumerate(sizes, start=1))
    assert all(padded <= max(64, 1.25 * rows) for rows, padded in enumerate(sizes, start=1))
    assert len(set(sizes)) <= 4 * 9  # four per power of two from 64 to 32768
    assert padded_rows(64) == 64 and padded_rows(65) == 80 and padded_rows(1000) == 1024


@pytest.mark.parametrize("fused", [True, False])
def test_the_bf16_network_computes_what_the_fp32_one_does_to_bf16_accuracy(fused, monkeypatch):
    if not fused:
        monkeypatch.setattr(precision, "_fused_linear_available", lambda dtype: False)
    torch.manual_seed(0)
    net = mlp(8, 4, 128)
    low = LowPrecisionMLP(copy.deepcopy(net), torch.bfloat16)
    x = torch.randn(3, 777, 8) * 3
    with torch.inference_mode():
        exact, approx = net(x), low(x)
    assert approx.dtype == torch.float32 and approx.shape == exact.shape
    error = (approx - exact).abs().max() / exact.abs().max()
    assert 0 < error < 0.03  # bf16 (8 bits of mantissa), not fp32, and not garbage


def test_a_planner_copy_follows_every_update_of_its_model():
    torch.manual_seed(0)
    model = TeammateModel(7)
    follower = PlannerCopy(model, torch.bfloat16)
    positions = states(500)
    before = follower.current().action_probs(positions)
    assert torch.allclose(before, model.action_probs(positions), atol=0.02)

    optimiser = torch.optim.Adam(model.parameters(), lr=0.05)
    for _ in range(5):  # move the weights well away
        optimiser.zero_grad()
        model.logits(positions)[..., 0].sum().backward()
        optimiser.step()
    after = follower.current().action_probs(positions)
    assert (after - before).abs().max() > 0.05
    assert torch.allclose(after, model.action_probs(positions), atol=0.02)

    model.load_state_dict(TeammateModel(7).state_dict())  # a loaded checkpoint is followed too
    assert torch.allclose(follower.current().action_probs(positions), model.action_probs(positions), atol=0.02)


def test_a_planner_copy_samples_like_its_model():
    torch.manual_seed(0)
    world, teammates = WorldModel(7), TeammateModel(7)
    low_world, low_teammates = planner_models("bf16", world, teammates)
    positions = states(4000, seed=1)
    joint = torch.randint(4, (4000, 4), generator=torch.Generator().manual_seed(2))
    exact, _ = world.sample_next(positions, joint)
    approx, _ = low_world.sample_next(positions, joint)
    assert (exact == approx).all(-1).all(-1).float().mean() > 0.95  # rounding rarely flips a predicted move
    drawn = low_teammates.sample_actions(positions, torch.Generator().manual_seed(3))
    expected = teammates.action_probs(positions).mean(0)  # [3, 4]
    frequency = torch.stack([(drawn == a).float().mean(0) for a in range(4)], dim=-1)
    assert torch.allclose(frequency, expected, atol=0.03)


def test_fp32_is_the_models_themselves_and_an_unknown_precision_is_refused():
    world, teammates = WorldModel(5), TeammateModel(5)
    assert planner_models("fp32", world, teammates) == (world, teammates)
    with pytest.raises(ValueError, match="precision='fp16' is invalid: choose one of fp32, bf16"):
        planner_models("fp16", world)


def test_a_per_slot_teammate_model_is_copied_network_by_network():
    torch.manual_seed(0)
    model = TeammateModel(7, slots="per_slot")
    low = PlannerCopy(model, torch.bfloat16).current()
    assert sum(isinstance(m, LowPrecisionMLP) for m in low.modules()) == 3
    positions = states(300)
    assert torch.allclose(low.action_probs(positions), model.action_probs(positions), atol=0.02)
    assert torch.allclose(low.own_probs(positions), model.own_probs(positions), atol=0.02)
