import pytest
import torch

from adhoc_torchrl.testing import reference as ref
from adhoc_torchrl.envs.paths import breadth_first_step, certified_first_step, first_step_on_shortest_path
from adhoc_torchrl.envs.rules import sample_start_positions


def crowded_states(size, generator, batch=3000):
    """Five entities packed into a small window: walls, detours and dead ends."""
    window = min(size, 4)
    cells = torch.rand(batch, window * window, generator=generator).argsort(-1)[:, :5]
    offset = torch.randint(size, (batch, 1, 2), generator=generator)
    return torch.remainder(torch.stack((cells // window, cells % window), -1) + offset, size)


def reference_first_steps(world, destinations, size):
    dest = {i: tuple(d) for i, d in enumerate(destinations)}
    return [ref.aware_action(world, i, size, None, dest, held_destination="random", path="shortest") for i in range(4)]


@pytest.mark.parametrize("size", [3, 4, 5, 6, 7, 10, pytest.param(20, marks=pytest.mark.slow)])
def test_first_step_matches_reference_search(size, generator):
    positions = torch.cat((crowded_states(size, generator), sample_start_positions(1000, size, generator)))
    destinations = torch.randint(size, (positions.shape[0], 4, 2), generator=generator)
    action, found = first_step_on_shortest_path(positions, destinations, size)
    for world, dest, a, f in zip(positions.tolist(), destinations.tolist(), action.tolist(), found.tolist()):
        world = [tuple(p) for p in world]
        for i, expected in enumerate(reference_first_steps(world, dest, size)):
            if world[1 + i] == tuple(dest[i]):
                continue  # at the destination the team rule moves toward the prey instead
            assert f[i] == (expected is not None), (world, dest, i)
            if expected is not None:
                assert a[i] == expected, (world, dest, i)


@pytest.mark.parametrize("size", [5, 10, 20])
def test_certificate_settles_most_and_agrees_with_search(size, generator):
    positions = sample_start_positions(2000, size, generator)
    destinations = torch.randint(size, (2000, 4, 2), generator=generator)
    action, found, settled = certified_first_step(positions, destinations, size)
    searched, reached = breadth_first_step(positions, destinations, size)
    arrived = (positions[:, 1:] == destinations).all(-1)
    check = settled & ~arrived
    assert torch.equal(found[check], reached[check])
    assert torch.equal(action[check & found], searched[check & found])
    assert check.float().mean() > 0.9
