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
    assert torch.equal(tables.around(ids), tables.step(ids.unsqueeze(0), torch.arange(4).view(-1, 1)))

    distance = tables.dist(ids.unsqueeze(1), ids.unsqueeze(0)).long()  # [N*N, N*N]
    assert torch.equal(distance, manhattan(cells.unsqueeze(1), cells.unsqueeze(0), size))
    assert distance.max() == 2 * (size // 2)


@pytest.mark.parametrize("size", [3, 4, 7, 20])
def test_signed_offset_is_the_short_way_round(size):
    src, dst = torch.meshgrid(torch.arange(size), torch.arange(size), indexing="ij")
    offset = signed_offset(src, dst, size)
    assert torch.equal(torch.remainder(src + offset, size), dst)  # it leads there
    assert (offset.abs() <= size // 2).all() and (offset > -size / 2).all()  # the short way, +N/2 on a tie


def test_tables_are_built_once_per_size_and_device():
    assert torus_tables(5) is torus_tables(5, "cpu")
    assert torus_tables(5) is not torus_tables(6)
