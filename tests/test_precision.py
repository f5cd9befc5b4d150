"""The planner's low-precision copies of the learned models (learning/precision.py)."""
import copy
import warnings

import pytest
import torch

from adhoc_torchrl.envs.rules import sample_start_positions
from adhoc_torchrl import machine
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


def network_and_inputs() -> tuple[torch.nn.Sequential, torch.Tensor]:
    torch.manual_seed(0)
    return mlp(8, 4, 128), torch.randn(3, 777, 8) * 3


def public_bf16(net: torch.nn.Sequential, x: torch.Tensor) -> torch.Tensor:
    """What the bf16 network computes through public torch alone, written out here."""
    flat = x.reshape(-1, 8).to(torch.bfloat16)
    rows = flat.shape[0]
    flat = torch.nn.functional.pad(flat, (0, 0, 0, padded_rows(rows) - rows))
    linears = [m for m in net if isinstance(m, torch.nn.Linear)]
    for i, layer in enumerate(linears):
        flat = torch.nn.functional.linear(flat, layer.weight.to(torch.bfloat16), layer.bias.to(torch.bfloat16))
        flat = flat if i == len(linears) - 1 else torch.relu(flat)
    return flat[:rows].float().view(*x.shape[:-1], -1)


def test_the_bf16_network_computes_what_the_fp32_one_does_to_bf16_accuracy(monkeypatch):
    monkeypatch.setattr(precision, "onednn_linear_pointwise", lambda: None)
    net, x = network_and_inputs()
    low = LowPrecisionMLP(copy.deepcopy(net), torch.bfloat16)
    with torch.inference_mode():
        exact, approx = net(x), low(x)
    assert approx.dtype == torch.float32 and approx.shape == exact.shape
    error = (approx - exact).abs().max() / exact.abs().max()
    assert 0 < error < 0.03  # bf16 (8 bits of mantissa), not fp32, and not garbage


def test_where_the_fused_op_is_absent_the_public_path_computes(monkeypatch):
    monkeypatch.setattr(precision, "onednn_linear_pointwise", lambda: None)
    net, x = network_and_inputs()
    low = LowPrecisionMLP(copy.deepcopy(net), torch.bfloat16)
    assert low.fused is None
    with torch.inference_mode():
        assert torch.equal(low(x), public_bf16(net, x))


def test_where_the_fused_op_fails_the_public_path_takes_over_for_good(monkeypatch):
    calls = []

    def failing(*args):
        calls.append(args)
        raise RuntimeError("could not create a primitive descriptor for the inner product forward propagation primitive")

    monkeypatch.setattr(precision, "onednn_linear_pointwise", lambda: failing)
    net, x = network_and_inputs()
    low = LowPrecisionMLP(copy.deepcopy(net), torch.bfloat16)
    with torch.inference_mode():
        with pytest.warns(RuntimeWarning, match="fused linear is unavailable here .could not create a primitive"):
            first = low(x)
        again = low(x)
    assert len(calls) == 1 and low.fused is None  # tried once, then never again
    expected = public_bf16(net, x)
    assert torch.equal(first, expected) and torch.equal(again, expected)


def test_the_fused_op_and_the_public_path_agree_to_bf16_rounding(monkeypatch):
    net, x = network_and_inputs()
    fused = LowPrecisionMLP(copy.deepcopy(net), torch.bfloat16)
    if fused.fused is None:
        pytest.skip("this torch build has no oneDNN fused linear")
    with torch.inference_mode(), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        through_op = fused(x)
    if fused.fused is None:
        pytest.skip("oneDNN's fused linear fails on this CPU (no bf16 instructions)")
    with torch.inference_mode():
        public = public_bf16(net, x)
    assert (through_op - public).abs().max() / public.abs().max() < 0.02


@pytest.mark.parametrize("flags, native", [
    ({"avx2"}, False),
    ({"avx2", "avx512f"}, False),
    ({"avx2", "avx512f", "avx512_bf16"}, True),
    ({"avx2", "amx_tile", "amx_bf16"}, True),
    (set(), False),
])
def test_bf16_is_native_on_cpus_with_avx512_bf16_or_amx_alone(flags, native):
    assert machine.native_bf16("cpu", flags) is native


def test_auto_is_bf16_where_bf16_is_native_and_fp32_elsewhere(monkeypatch):
    for native, chosen in ((True, "bf16"), (False, "fp32")):
        monkeypatch.setattr(precision, "native_bf16", lambda device, native=native: native)
        assert precision.resolved_precision("auto") == chosen
        assert precision.resolved_precision("fp32") == "fp32" and precision.resolved_precision("bf16") == "bf16"
    with pytest.raises(ValueError, match="precision='fp16' is invalid: choose one of auto, fp32, bf16"):
        precision.resolved_precision("fp16")


def test_the_machine_record_reads_the_cpu_model_and_its_flags(tmp_path, monkeypatch):
    cpuinfo = tmp_path / "cpuinfo"
    cpuinfo.write_text("processor\t: 0\nmodel name\t: Some CPU 9000\nflags\t\t: fpu sse2 avx2 avx512f amx_tile\n\n"
                       "processor\t: 1\nmodel name\t: Some CPU 9000\nflags\t\t: fpu sse2 avx2 avx512f amx_tile\n")
    monkeypatch.setattr(machine, "CPUINFO", cpuinfo)
    machine._cpuinfo.cache_clear()
    try:
        record = machine.machine_record()
        assert record["cpu"] == "Some CPU 9000" and record["torch"] == torch.__version__
        assert record["cpu_flags"] == {"avx512_bf16": False, "amx_bf16": False, "amx_tile": True, "avx512f": True,
                                       "avx2": True}
        assert not machine.native_bf16("cpu")  # AMX tiles without amx_bf16 compute no bf16
        assert machine.machine_line().startswith("machine: Some CPU 9000; flags amx_tile avx512f avx2 (not avx512_bf16 amx_bf16)")
    finally:
        machine._cpuinfo.cache_clear()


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
