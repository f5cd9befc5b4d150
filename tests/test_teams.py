import pytest
import torch

from adhoc_torchrl.testing import reference as ref
from adhoc_torchrl.testing.play import team_states
from adhoc_torchrl.envs.registry import make_team
from adhoc_torchrl.envs.teams import aware, greedy
from adhoc_torchrl.envs.torus import ACTION_NAMES, DOWN, LEFT, RIGHT, UP

ACTION_ORDER = ["up", "down", "left", "right"]

# (team, options): the defaults (the thesis code's rules) and every variant option.
VARIANTS = [
    ("greedy", {}),
    ("greedy", {"cell_order": ACTION_ORDER}),
    ("aware", {}),
    ("aware", {"held_destination": "random"}),
    ("aware", {"path": "shortest"}),
    ("aware", {"path": "shortest", "held_destination": "random", "cell_order": ACTION_ORDER}),
]


def variant_id(variant) -> str:
    name, options = variant
    return "-".join([name, *(f"{k}={'/'.join(v) if isinstance(v, list) else v}" for k, v in options.items())])


def reference_actions(name, options, world, size):
    """The reference rule for each predator; ``path=thesis`` is the batched stand-in's rule."""
    order = tuple(ACTION_NAMES.index(c) for c in options.get("cell_order", ["right", "left", "up", "down"]))
    if name == "greedy":
        return [ref.greedy_action(world, i, size, None, order) for i in range(4)]
    dest = ref.aware_destinations(world, size, order)
    path = "stand_in" if options.get("path", "thesis") == "thesis" else "shortest"
    held = options.get("held_destination", "approach")
    return [ref.aware_action(world, i, size, None, dest, order, held, path) for i in range(4)]


def as_world(row) -> list[tuple[int, int]]:
    return [tuple(p) for p in row]


@pytest.mark.parametrize("variant", VARIANTS, ids=variant_id)
@pytest.mark.parametrize("size", [3, 4, 5, 6, *(pytest.param(size, marks=pytest.mark.slow) for size in (10, 20))])
def test_deterministic_actions_match_reference(variant, size, generator):
    name, options = variant
    team = make_team(name, **options)
    states = team_states(team, size, generator, batch=100 if size == 20 else 300)
    actions = team(states, size, generator).tolist()
    checked = 0
    for world, got in zip(states.tolist(), actions):
        world = as_world(world)
        for i, expected in enumerate(reference_actions(name, options, world, size)):
            if expected is not None:
                assert got[i] == expected, (name, options, size, world, i)
                checked += 1
    assert checked > 0.5 * 4 * len(states)


@pytest.mark.parametrize("size", [5, *(pytest.param(size, marks=pytest.mark.slow) for size in (10, 20))])
def test_aware_follows_the_thesis_path_search(size, generator):
    """The default aware team against the thesis code's A* itself, on states the
    team visits: exact wherever no other predator stands on a cell the search
    around the prey alone tested, and close elsewhere (96-97% here; docs/world.md
    explains why a batched rule cannot replay the heap's ties exactly)."""
    states = team_states(aware, size, generator, batch=150, steps=15)
    actions = aware(states, size, generator).tolist()
    untouched = agree = total = 0
    for world, got in zip(states.tolist(), actions):
        world = as_world(world)
        dest = ref.aware_destinations(world, size)
        for i in range(4):
            expected = ref.aware_action(world, i, size, None, dest)
            if expected is None:
                continue
            total += 1
            agree += got[i] == expected
            me, prey = world[1 + i], world[0]
            if me == dest[i]:
                continue
            tested = set()
            ref.thesis_astar(me, dest[i], {prey}, size, tested)
            if not any(p in tested for j, p in enumerate(world[1:]) if j != i and p != dest[i]):
                assert got[i] == expected, (size, world, i)
                untouched += 1
    assert untouched > 0.08 * total
    assert agree / total > 0.93


def fallback_state(name, options, size, generator):
    """A state where some predator's rule falls back to a random move."""
    team = make_team(name, **options)
    for world in team_states(team, size, generator, batch=1000).tolist():
        world = as_world(world)
        for i, expected in enumerate(reference_actions(name, options, world, size)):
            if expected is None:
                return world, i
    raise AssertionError("no fallback state found")


@pytest.mark.parametrize("variant", [VARIANTS[0], VARIANTS[2], VARIANTS[3]], ids=variant_id)
def test_random_fallback_is_uniform(variant, generator):
    size, batch = 5, 8000
    world, i = fallback_state(*variant, size, generator)
    actions = make_team(variant[0], **variant[1])(torch.tensor([world]).expand(batch, 5, 2), size, generator)[:, i]
    counts = torch.bincount(actions, minlength=4).float()
    expected = batch / 4
    assert ((counts - expected).abs() < 5 * expected**0.5).all(), counts


def test_greedy_hand_worked_example():
    # 7x7: prey at (3, 3); predator 0 at (0, 3): nearest free prey-neighbour (2, 3),
    # 2 steps along x -> right. Predator 1 adjacent below the prey -> up, into the prey.
    state = torch.tensor([[[3, 3], [0, 3], [3, 2], [6, 6], [5, 0]]])
    actions = greedy(state, 7, None)[0].tolist()
    assert actions[0] == 3 and actions[1] == 0


def test_greedy_breaks_ties_in_the_thesis_cell_order():
    # 7x7: prey at (3, 3), predator 0 at (1, 1): the cells left (2, 3) and below
    # (3, 2) of the prey are both 3 away. Scanned right, left, up, down, the left
    # cell wins: dx = 1 <= dy = 2, so the y step, up. Scanned up, down, left,
    # right, the cell below wins: dx = 2 > dy = 1, so the x step, right.
    state = torch.tensor([[[3, 3], [1, 1], [6, 6], [5, 6], [6, 5]]])
    assert greedy(state, 7, None)[0, 0] == 0
    assert greedy(state, 7, None, cell_order=(UP, DOWN, LEFT, RIGHT))[0, 0] == 3


def test_aware_heads_for_a_destination_a_teammate_holds(generator):
    # 9x9, prey at (4, 4). Predator 0 at (4, 0) is assigned the cell below the prey,
    # (4, 3), where predator 1 stands. The thesis code heads there (up); with
    # held_destination=random the destination counts as unreachable.
    state = torch.tensor([[[4, 4], [4, 0], [4, 3], [0, 4], [8, 4]]])
    assert ref.aware_destinations(as_world(state[0].tolist()), 9)[0] == (4, 3)
    assert aware(state, 9, None)[0, 0] == 0
    moves = aware(state.expand(4000, 5, 2), 9, generator, held_destination="random")[:, 0]
    assert torch.bincount(moves, minlength=4).min() > 800


def test_aware_takes_the_thesis_first_step_among_equal_ones():
    # 10x10, prey at (3, 1): predator 0 at (0, 0) is assigned (2, 1), two right and one
    # up. Both first steps start a shortest path; the thesis's search takes the x
    # step (right) this close, a shortest path in action order takes up.
    state = torch.tensor([[[3, 1], [0, 0], [3, 7], [6, 7], [6, 2]]])
    assert aware(state, 10, None)[0, 0] == 3
    assert aware(state, 10, None, path="shortest")[0, 0] == 0
    assert ref.aware_action(as_world(state[0].tolist()), 0, 10, None) == 3


def test_aware_detours_around_a_wall():
    # 9x9, cells scanned up, down, left, right: predator 0 at (4, 0) is assigned
    # (4, 4), below the prey. Predator 1 on (4, 1) blocks the straight way up and
    # the prey the way round the torus, so the shortest path steps sideways
    # first: left, first in action order.
    state = torch.tensor([[[4, 5], [4, 0], [4, 1], [0, 8], [8, 8]]])
    order = (UP, DOWN, LEFT, RIGHT)
    world = as_world(state[0].tolist())
    assert ref.aware_destinations(world, 9, order)[0] == (4, 4)
    expected = ref.aware_action(world, 0, 9, None, cell_order=order, path="shortest")
    got = aware(state, 9, None, cell_order=order, path="shortest")[0].tolist()
    assert got[0] == expected == 2


def test_unknown_team_is_a_clear_error():
    with pytest.raises(ValueError, match="team 'nope' is unknown: choose one of greedy, aware"):
        make_team("nope")


@pytest.mark.parametrize(
    "options, message",
    [
        ({"path": "astar"}, r"team.path='astar' is invalid: choose one of thesis, shortest"),
        ({"held_destination": "wait"}, r"team.held_destination='wait' is invalid: choose one of approach, random"),
        ({"cell_order": ["up", "up", "left", "right"]}, r"team.cell_order=\['up', 'up', 'left', 'right'\] is invalid"),
        ({"speed": 2}, r"team.speed is not an option of team aware: choose from epsilon, cell_order, held_destination, path"),
    ],
)
def test_bad_team_options_are_clear_errors(options, message):
    with pytest.raises(ValueError, match=message):
        make_team("aware", **options)


def test_the_option_names_are_the_action_order():
    from adhoc_torchrl.envs.options import CELL_ORDER, MOVE_NAMES
    from adhoc_torchrl.envs.thesis_path import NEIGHBOUR_ORDER

    assert MOVE_NAMES == ACTION_NAMES[:4]
    assert tuple(MOVE_NAMES.index(name) for name in CELL_ORDER) == NEIGHBOUR_ORDER
