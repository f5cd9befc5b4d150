"""The compiled learned step (planning/fused_step.py) against the models' torch methods:
the same next states, rewards, captures and teammate actions from the same draws."""
import warnings

import pytest
import torch

from adhoc_torchrl.envs.torus import deltas
from adhoc_torchrl.learning.features import teammate_features
from adhoc_torchrl.learning.precision import planner_models
from adhoc_torchrl.learning.teammate_model import TeammateModel
from adhoc_torchrl.learning.world_models import CategoricalWorldModel, WorldModel
from adhoc_torchrl.planning import fused_step
from adhoc_torchrl.planning.simulators import PursuitSimulator, learned_simulator, plastic_nn_simulator

pytestmark = pytest.mark.skipif(not fused_step.available(), reason="numba is not installed")

BATCH = 3000


def crowded_states(batch: int, size: int, seed: int) -> torch.Tensor:
    """[batch, 5, 2] valid states that make every rule fire: the five entities on
    distinct cells of a 3 x 3 block (clashes, captures), the block mostly across the
    torus's edges (wrap-around); a quarter of them captures (the prey's four
    neighbours held by the predators in a random order)."""
    g = torch.Generator().manual_seed(seed)
    block = torch.stack(torch.meshgrid(torch.arange(3), torch.arange(3), indexing="ij"), -1).view(9, 2)
    cells = torch.stack([block[torch.randperm(9, generator=g)[:5]] for _ in range(batch)])  # [batch, 5, 2]
    corner = torch.where(torch.rand(batch, 1, 2, generator=g) < 0.7,
                         torch.randint(size - 2, size, (batch, 1, 2), generator=g),
                         torch.randint(size, (batch, 1, 2), generator=g))
    states = torch.remainder(cells + corner, size)
    captures = torch.arange(batch) % 4 == 0
    prey = torch.randint(size, (batch, 1, 2), generator=g)
    around = deltas()[:4][torch.stack([torch.randperm(4, generator=g) for _ in range(batch)])]  # [batch, 4, 2]
    surrounded = torch.remainder(torch.cat((prey, prey + around), 1), size)
    return torch.where(captures.view(-1, 1, 1), surrounded, states)


def spread(world, states: torch.Tensor, joint: torch.Tensor) -> None:
    """Scale ``world``'s output layer so an untrained model's displacements spread over
    several cells (legal moves, illegal ones, clashes), and centre its capture head's
    logits so that it says both yes and no."""
    with torch.no_grad():
        scale = 1.5 / world.raw_output(states, joint).std()
        for net in (world.net.prey, world.net.predator) if world.inputs == "egocentric" else (world.net,):
            net[-1].weight.mul_(scale)
            net[-1].bias.mul_(scale)
        world.capture_head.net[-1].bias.sub_(world.capture_head.logits(states).median())


def models(kind: type, size: int, slots: str = "shared", seed: int = 0, inputs: str = "absolute",
           teammate_inputs: str = "thesis"):
    torch.manual_seed(seed)
    world, teammates = kind(size, inputs=inputs), TeammateModel(size, slots=slots, inputs=teammate_inputs)
    states = crowded_states(BATCH, size, seed + 1)
    spread(world, states, torch.randint(4, (BATCH, 4), generator=torch.Generator().manual_seed(seed)))
    return world, teammates, states


def steps_of(simulator: PursuitSimulator, states: torch.Tensor, actions: torch.Tensor, seed: int):
    """The step's outputs, its teammates' actions from the same draws, and the
    generator's state after it (the same draws taken, no more, no fewer)."""
    g = torch.Generator().manual_seed(seed)
    teammates = simulator.teammates(states, torch.Generator().manual_seed(seed + 1))
    return (*simulator.step(states, actions, g), teammates, g.get_state())


@pytest.mark.parametrize("inputs", ["absolute", "relative", "egocentric"])
@pytest.mark.parametrize("size", [5, 10, 20])
@pytest.mark.parametrize("kind", [WorldModel, CategoricalWorldModel])
def test_the_fused_step_is_the_torch_step(kind, size, inputs):
    world, teammates, states = models(kind, size, inputs=inputs)
    actions = torch.randint(4, (BATCH,), generator=torch.Generator().manual_seed(2))
    torch_path = learned_simulator(world, teammates, fused=False)
    fused = learned_simulator(world, teammates)
    assert isinstance(fused.dynamics, fused_step.FusedDynamics)
    assert isinstance(fused.teammates, fused_step.FusedTeammates)
    for seed in range(3):
        expected, got = steps_of(torch_path, states, actions, seed), steps_of(fused, states, actions, seed)
        for name, want, have in zip(("next states", "reward", "captured", "teammates", "draws"), expected, got):
            assert torch.equal(want, have), (name, kind.__name__, size, seed)
    # the states made every rule fire: moves across the edges, repairs, captures and not
    nxt, _, captured = expected[:3]
    assert ((nxt - states).abs() == size - 1).any()
    assert captured.any() and not captured.all()
    joint = torch.cat((actions.view(-1, 1), teammates.sample_actions(states)), -1)
    assert world.most_likely_next(states, joint)[1].any()


def test_categorical_without_redraws_repairs_as_the_torch_path():
    world, teammates, states = models(CategoricalWorldModel, 7)
    world.max_redraws = 0
    actions = torch.randint(4, (BATCH,), generator=torch.Generator().manual_seed(3))
    expected = steps_of(learned_simulator(world, teammates, fused=False), states, actions, 0)
    got = steps_of(learned_simulator(world, teammates), states, actions, 0)
    assert all(torch.equal(want, have) for want, have in zip(expected, got))


@pytest.mark.parametrize("kind", [WorldModel, CategoricalWorldModel])
def test_the_planner_copies_and_per_slot_teammates_step_alike(kind):
    world, teammates, states = models(kind, 10, slots="per_slot", seed=4)
    low_world, low_teammates = planner_models("bf16", world, teammates)
    actions = torch.randint(4, (BATCH,), generator=torch.Generator().manual_seed(5))
    expected = steps_of(learned_simulator(low_world, low_teammates, fused=False), states, actions, 7)
    got = steps_of(learned_simulator(low_world, low_teammates), states, actions, 7)
    assert all(torch.equal(want, have) for want, have in zip(expected, got))


@pytest.mark.parametrize("teammate_inputs", ["thesis", "targets"])
@pytest.mark.parametrize("size", [5, 20])
def test_plastic_nn_samples_its_teammates_as_the_model_does(size, teammate_inputs):
    _, teammates, states = models(WorldModel, size, teammate_inputs=teammate_inputs)
    simulator = plastic_nn_simulator(teammates, size)
    assert isinstance(simulator.teammates, fused_step.FusedTeammates)
    draws = [simulator.teammates(states, torch.Generator().manual_seed(8)),
             teammates.sample_actions(states, torch.Generator().manual_seed(8))]
    assert torch.equal(*draws)


@pytest.mark.parametrize("size", [4, 5, 10, 20])
def test_the_compiled_targets_view_is_the_torch_one(size):
    _, teammates, states = models(WorldModel, size, teammate_inputs="targets")
    compiled = torch.empty((BATCH, 3, 35))
    fused_step._teammate_features(states.numpy(), size, True, compiled.numpy())
    assert torch.equal(compiled, teammate_features(states, size, "targets"))


def test_a_joint_action_out_of_range_is_refused():
    world, teammates, states = models(WorldModel, 5)
    joint = torch.full((BATCH, 4), 4)
    with pytest.raises(ValueError, match="out of range"):
        fused_step.FusedDynamics(world)(states, joint, None)


def test_other_samplers_and_models_keep_their_own_methods():
    class Stub:
        def sample_actions(self, positions, generator=None):
            return torch.zeros((positions.shape[0], 3), dtype=torch.long)

    stub = Stub()
    assert fused_step.fused_teammates(stub) == stub.sample_actions


def test_without_numba_the_torch_path_serves_with_one_warning(monkeypatch):
    world, teammates, _ = models(WorldModel, 5)
    monkeypatch.setattr(fused_step, "njit", None)
    monkeypatch.setattr(fused_step, "_warned", False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        first, second = learned_simulator(world, teammates), learned_simulator(world, teammates)
    assert [str(w.message).startswith("numba is not installed") for w in caught] == [True]
    assert first.dynamics == world.sample_next and second.teammates == teammates.sample_actions
