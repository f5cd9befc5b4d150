import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from adhoc_torchrl.learning.features import (
    capture_features,
    displacement_class,
    joint_action_one_hot,
    predator_features,
    state_features,
    teammate_features,
)
from adhoc_torchrl.envs.rules import sample_start_positions


def state(*cells):
    return torch.tensor([cells], dtype=torch.long)


# Thesis §5.3.1 on a 5x5 torus, its "teammate 1" being predator 1 at (4, 2).
# Prey (0, 2) lies one cell right across the edge; predator 2 at (4, 4) is
# (0, 2) away; predator 3 at (2, 2) is (-2, 0) away; predator 0 at (0, 0) is
# (1, -2) away, across the edge again.
THESIS = state((0, 2), (0, 0), (4, 2), (4, 4), (2, 2))


def test_thesis_example():
    assert predator_features(THESIS, 5)[0, 1].tolist() == [1, 0, 0, 2, -2, 0, 1, -2]


def test_every_row_of_the_thesis_state_worked_by_hand():
    # Offsets on the 5x5 torus lie in [-2, 2]; nearest first, ties by lower index.
    predator_0 = [0, 2, -1, -1, -1, 2, 2, 2]  # from (0, 0): prey (0, 2); p2 (-1, -1) d2, p1 (-1, 2) d3, p3 (2, 2) d4
    teammate_1 = [1, 0, 0, 2, -2, 0, 1, -2]  # the thesis's own example
    teammate_2 = [1, -2, 1, 1, 0, -2, -2, -2]  # from (4, 4): p0 (1, 1) and p1 (0, -2) tie at 2, p0 first; p3 d4
    teammate_3 = [-2, 0, 2, 0, -2, -2, 2, 2]  # from (2, 2): p1 (2, 0) d2; p0 and p2 tie at 4, p0 first
    assert predator_features(THESIS, 5).tolist() == [[predator_0, teammate_1, teammate_2, teammate_3]]
    assert teammate_features(THESIS, 5).tolist() == [[teammate_1, teammate_2, teammate_3]]


def test_equal_distances_go_by_index():
    # predators 2 and 3 swapped: both at distance 2, so the lower index comes first
    swapped = state((0, 2), (0, 0), (4, 2), (2, 2), (4, 4))
    assert predator_features(swapped, 5)[0, 1].tolist() == [1, 0, -2, 0, 0, 2, 1, -2]


def test_half_way_offset_on_even_world_is_positive():
    # 4x4: the prey is exactly half the world away along x
    features = predator_features(state((2, 0), (0, 0), (0, 1), (3, 3), (1, 2)), 4)[0, 0]
    assert features[:2].tolist() == [2, 0]
    assert features[2:].tolist() == [0, 1, -1, -1, 1, 2]


def test_batched_over_leading_dims():
    positions = sample_start_positions(12, 7, torch.Generator().manual_seed(0)).view(3, 4, 5, 2)
    assert torch.equal(predator_features(positions, 7).view(12, 4, 8), predator_features(positions.view(12, 5, 2), 7))


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), size=st.integers(3, 12), perm=st.permutations([1, 2, 3, 4]))
def test_relabelling_predators_permutes_rows_only(seed, size, perm):
    positions = sample_start_positions(1, size, torch.Generator().manual_seed(seed))
    relabelled = positions[:, [0, *perm]]
    before, after = predator_features(positions, size)[0], predator_features(relabelled, size)[0]
    for new_row, old_entity in enumerate(perm):
        old, new = before[old_entity - 1].view(4, 2), after[new_row].view(4, 2)
        assert torch.equal(old[0], new[0])  # the prey offset
        assert torch.equal(old[1:].abs().sum(-1), new[1:].abs().sum(-1))  # nearest first, same distances
        assert sorted(map(tuple, old[1:].tolist())) == sorted(map(tuple, new[1:].tolist()))  # same offsets


def reference_view(cells: list[tuple[int, int]], viewer: int, size: int) -> list[int]:
    """Predator ``viewer``'s row, one state at a time in plain Python (the spec's words)."""
    def offset(src, dst):
        return [((d - s + (size - 1) // 2) % size) - (size - 1) // 2 for s, d in zip(src, dst)]
    me = cells[1 + viewer]
    others = sorted((q for q in range(4) if q != viewer),
                    key=lambda q: (sum(map(abs, offset(me, cells[1 + q]))), q))
    return offset(me, cells[0]) + [v for q in others for v in offset(me, cells[1 + q])]


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), size=st.sampled_from([3, 4, 5, 6, 10, 11, 20, 56]))
def test_rows_match_a_one_state_reference(seed, size):
    # crowded starts (many equal distances) and spread ones, every predator's row
    g = torch.Generator().manual_seed(seed)
    positions = torch.cat((sample_start_positions(64, min(size, 4), g), sample_start_positions(64, size, g)))
    features = predator_features(positions, size)
    for b in range(0, 128, 7):
        cells = [tuple(c) for c in positions[b].tolist()]
        assert features[b].long().tolist() == [reference_view(cells, v, size) for v in range(4)]


AROUND_PREY = [(0, 1), (0, -1), (-1, 0), (1, 0)]  # the cells above, below, left and right of the prey


def reference_targets(cells: list[tuple[int, int]], viewer: int, size: int) -> list[int]:
    """Predator ``viewer``'s ``targets`` row after the thesis's 8, one state at a time."""
    def distance(a, b):
        return sum(min((p - q) % size, (q - p) % size) for p, q in zip(a, b))
    me = cells[1 + viewer]
    others = sorted((q for q in range(4) if q != viewer), key=lambda q: (distance(me, cells[1 + q]), q))
    targets = [((cells[0][0] + dx) % size, (cells[0][1] + dy) % size) for dx, dy in AROUND_PREY]
    reach = [[distance(cells[1 + q], cell) for cell in targets] for q in [viewer, *others]]
    nearer = [sum(reach[k][c] < reach[0][c] for k in (1, 2, 3)) for c in range(4)]
    as_near = [sum(reach[k][c] == reach[0][c] for k in (1, 2, 3)) for c in range(4)]
    return [d for row in reach for d in row] + nearer + as_near + [int(q < viewer) for q in others]


def test_the_targets_view_of_the_thesis_state_worked_by_hand():
    # teammate 1 at (4, 2), prey at (0, 2): the cells around the prey are (0, 3), (0, 1),
    # (4, 2) (its own cell) and (1, 2); its others nearest first are p2 (4, 4), p3 (2, 2), p0 (0, 0)
    row = teammate_features(THESIS, 5, "targets")[0, 0].long().tolist()
    assert row[:8] == [1, 0, 0, 2, -2, 0, 1, -2]
    assert row[8:24] == [2, 2, 0, 2,   2, 3, 2, 4,   3, 3, 2, 1,   2, 1, 3, 3]  # p1, p2, p3, p0 to each cell
    assert row[24:28] == [0, 1, 0, 1]  # p0 is one from the cell below, p3 one from the right one
    assert row[28:32] == [2, 0, 0, 0]  # p2 and p0 are as far from the cell above as p1
    assert row[32:] == [0, 0, 1]  # of p2, p3, p0 only p0 has a lower index than predator 1


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), size=st.sampled_from([3, 4, 5, 6, 10, 11, 20]))
def test_targets_rows_match_a_one_state_reference(seed, size):
    g = torch.Generator().manual_seed(seed)
    positions = torch.cat((sample_start_positions(64, min(size, 4), g), sample_start_positions(64, size, g)))
    features = predator_features(positions, size, inputs="targets")
    assert features.shape == (128, 4, 35)
    assert torch.equal(features[..., :8], predator_features(positions, size))
    for b in range(0, 128, 7):
        cells = [tuple(c) for c in positions[b].tolist()]
        assert features[b, :, 8:].long().tolist() == [reference_targets(cells, v, size) for v in range(4)]


def test_unknown_teammate_inputs_are_refused_by_name():
    try:
        predator_features(THESIS, 5, inputs="cells")
    except ValueError as exc:
        assert "'cells'" in str(exc) and "thesis, targets" in str(exc)
    else:
        raise AssertionError("unknown teammate inputs were accepted")


def test_state_features_and_one_hot():
    assert state_features(THESIS).tolist() == [[0, 2, 0, 0, 4, 2, 4, 4, 2, 2]]
    one_hot = joint_action_one_hot(torch.tensor([[0, 3, 1, 2]]))
    assert one_hot.tolist() == [[1, 0, 0, 0, 0, 0, 0, 1, 0, 1, 0, 0, 0, 0, 1, 0]]


def test_capture_features_ignore_which_predator_is_where():
    capture = state((0, 0), (0, 1), (1, 0), (0, 4), (4, 0))
    expected = [[-1, 0, 0, -1, 0, 1, 1, 0]]
    for perm in ([1, 2, 3, 4], [4, 3, 2, 1], [2, 4, 1, 3]):
        assert capture_features(capture[:, [0, *perm]], 5).tolist() == expected


def test_displacement_class_across_the_edge():
    before = state((0, 0), (4, 4), (2, 2), (0, 3), (3, 0))
    after = state((0, 4), (0, 4), (2, 2), (4, 3), (3, 1))  # down, right, stay, left, up
    assert displacement_class(before, after, 5).tolist() == [[1, 3, 4, 2, 0]]


def test_displacement_class_rejects_jumps():
    before = state((0, 0), (4, 4), (2, 2), (0, 3), (3, 0))
    after = state((1, 1), (4, 4), (2, 2), (0, 3), (3, 0))
    try:
        displacement_class(before, after, 5)
    except ValueError as exc:
        assert "[1, 1]" in str(exc) and "not a pursuit move" in str(exc)
    else:
        raise AssertionError("a diagonal jump was accepted")
