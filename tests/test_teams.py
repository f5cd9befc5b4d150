import pytest
import torch

import reference as ref
from adhoc_torchrl.teams import aware, greedy, make_team
from adhoc_torchrl.world import sample_start_positions, transition

TEAMS = {"greedy": (greedy, ref.greedy_action), "aware": (aware, ref.aware_action)}


def states_to_check(team, size, generator, batch=300, steps=12):
    """Random starts plus the states the team itself visits: those crowd the prey,
    where blocked steps and detours happen."""
    positions = sample_start_positions(batch, size, generator)
    seen = [positions]
    for _ in range(steps):
        positions, _ = transition(positions, team(positions, size, generator), size, generator)
        seen.append(positions)
    return torch.cat(seen)


def reference_actions(name, world, size):
    dest = ref.aware_destinations(world, size) if name == "aware" else None
    rule = TEAMS[name][1]
    return [rule(world, i, size, None) if name == "greedy" else rule(world, i, size, None, dest) for i in range(4)]


@pytest.mark.parametrize("name", list(TEAMS))
@pytest.mark.parametrize("size", [3, 4, 5, 6, 10, 20])
def test_deterministic_actions_match_reference(name, size, generator):
    team = TEAMS[name][0]
    states = states_to_check(team, size, generator)
    actions = team(states, size, generator).tolist()
    checked = 0
    for world, got in zip(states.tolist(), actions):
        world = [tuple(p) for p in world]
        for i, expected in enumerate(reference_actions(name, world, size)):
            if expected is not None:
                assert got[i] == expected, (name, size, world, i)
                checked += 1
    assert checked > 0.5 * 4 * len(states)


def fallback_state(name, size, generator):
    """A state where some predator's rule falls back to a random move."""
    team = TEAMS[name][0]
    for world in states_to_check(team, size, generator, batch=500).tolist():
        world = [tuple(p) for p in world]
        for i, expected in enumerate(reference_actions(name, world, size)):
            if expected is None:
                return world, i
    raise AssertionError("no fallback state found")


@pytest.mark.parametrize("name", list(TEAMS))
def test_random_fallback_is_uniform(name, generator):
    size, batch = 5, 8000
    world, i = fallback_state(name, size, generator)
    actions = TEAMS[name][0](torch.tensor([world]).expand(batch, 5, 2), size, generator)[:, i]
    counts = torch.bincount(actions, minlength=4).float()
    expected = batch / 4
    assert ((counts - expected).abs() < 5 * expected**0.5).all(), counts


def test_greedy_hand_worked_example():
    # 7x7: prey at (3, 3); predator 0 at (0, 3): nearest free prey-neighbour (2, 3),
    # 2 steps along x -> right. Predator 1 adjacent below the prey -> up, into the prey.
    state = torch.tensor([[[3, 3], [0, 3], [3, 2], [6, 6], [5, 0]]])
    actions = greedy(state, 7, None)[0].tolist()
    assert actions[0] == 3 and actions[1] == 0


def test_aware_detours_around_a_wall():
    # 9x9: predator 0 at (4, 0) is assigned (4, 4), below the prey. Predator 1 on
    # (4, 1) blocks the straight way up and the prey the way round the torus, so
    # the shortest path steps sideways first: left, first in direction order.
    state = torch.tensor([[[4, 5], [4, 0], [4, 1], [0, 8], [8, 8]]])
    world = [tuple(p) for p in state[0].tolist()]
    expected = reference_actions("aware", world, 9)
    got = aware(state, 9, None)[0].tolist()
    assert got[0] == expected[0] == 2


def test_unknown_team_is_a_clear_error():
    with pytest.raises(ValueError, match="team 'nope' is unknown: choose one of greedy, aware"):
        make_team("nope")
