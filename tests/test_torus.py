import pytest
import torch

from adhoc_torchrl.envs.torus import DELTAS, manhattan, signed_offset, torus_tables


@pytest.mark.parametrize("size", [3, 4, 7, 20])
def test_tables_agree_with_the_arithmetic(size):
    tables = torus_tables(size)
    x, y = torch.meshgrid(torch.arange(size), torch.arange(size), indexing="ij")
    cells = torch.stack((x.flatten(), y.flatten()), -1)  # every cell, [N*N, 2]
    ids = tables.ids(cells)
    assert torch.equal(tables.cells(ids), cells)
    assert torch.equal(tables.x16(ids).long(), cells[:, 0]) and torch.equal(tables.y16(ids).long(), cells[:, 1])

    for action in range(5):
        moved = torch.remainder(cells + DELTAS[action], size)
        assert torch.equal(tables.step(ids, torch.full_like(ids, action)), tables.ids(moved))

    distance = tables.dist(ids.unsqueeze(1), ids.unsqueeze(0)).long()  # [N*N, N*N]
    assert torch.equal(distance, manhattan(cells.unsqueeze(1), cells.unsqueeze(0), size))
    assert distance.max() == 2 * (size // 2)


# Hand-worked neighbours in action order up (y+1), down (y-1), left (x-1), right (x+1).
AROUND = {
    5: {
        (0, 0): [(0, 1), (0, 4), (4, 0), (1, 0)],  # down and left wrap
        (4, 4): [(4, 0), (4, 3), (3, 4), (0, 4)],  # up and right wrap
        (2, 3): [(2, 4), (2, 2), (1, 3), (3, 3)],
        (0, 4): [(0, 0), (0, 3), (4, 4), (1, 4)],
    },
    3: {
        (0, 0): [(0, 1), (0, 2), (2, 0), (1, 0)],
        (2, 1): [(2, 2), (2, 0), (1, 1), (0, 1)],
    },
}


@pytest.mark.parametrize("size", sorted(AROUND))
def test_around_and_step_reach_hand_worked_cells(size):
    tables = torus_tables(size)
    cells = torch.tensor(list(AROUND[size]))  # [K, 2]
    expected = torch.tensor(list(AROUND[size].values())).transpose(0, 1)  # [4 directions, K, 2]
    ids = tables.ids(cells)
    assert torch.equal(tables.cells(tables.around(ids)), expected)
    for action in range(4):
        assert torch.equal(tables.cells(tables.step(ids, torch.full_like(ids, action))), expected[action])
    assert torch.equal(tables.cells(tables.step(ids, torch.full_like(ids, 4))), cells)  # stay
    # leading dims are kept, the direction comes first: [1, K] cells -> [4, 1, K] neighbours
    assert torch.equal(tables.cells(tables.around(ids.view(1, -1))), expected.unsqueeze(1))


@pytest.mark.parametrize("size", [3, 4, 7, 20])
def test_signed_offset_is_the_short_way_round(size):
    src, dst = torch.meshgrid(torch.arange(size), torch.arange(size), indexing="ij")
    offset = signed_offset(src, dst, size)
    assert torch.equal(torch.remainder(src + offset, size), dst)  # it leads there
    assert (offset.abs() <= size // 2).all() and (offset > -size / 2).all()  # the short way, +N/2 on a tie


def test_tables_are_built_once_per_size_and_device():
    assert torus_tables(5) is torus_tables(5, "cpu")
    assert torus_tables(5) is not torus_tables(6)
