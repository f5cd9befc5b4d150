"""The thesis path table (envs/thesis_path.py): every search it holds is the thesis
code's A* around the prey (adhoc_torchrl/testing/reference.py), and it runs only the searches a
lookup needs."""
import pytest
import torch

from adhoc_torchrl.testing import reference as ref

from adhoc_torchrl.envs import thesis_path
from adhoc_torchrl.envs.thesis_path import UNSEARCHED, ThesisPathTable
from adhoc_torchrl.envs.torus import NUM_MOVES


@pytest.mark.parametrize("size", [3, 4, 5, 6, 9])
def test_every_search_of_the_table_is_the_thesis_search_around_the_prey(size):
    table = ThesisPathTable(size, torch.device("cpu")).searched(torch.arange(size * size * NUM_MOVES))
    cells = size * size
    for key in range(cells * NUM_MOVES):
        offset, side = divmod(key, NUM_MOVES)
        dest = (offset // size, offset % size)
        prey = ref.move(dest, side, size)
        got_tested = {c for c in range(cells) if table.touched[key * cells + c]}
        if offset == 0 or prey == (0, 0):  # on its destination, or the prey on the predator: no search
            assert table.first[key] == -1 and not got_tested
            continue
        tested = set()
        first = ref.thesis_astar((0, 0), dest, {prey}, size, tested)
        assert int(table.first[key]) == (-1 if first is None else first), (size, key)
        assert got_tested == {x * size + y for x, y in tested}, (size, key)


def test_a_lookup_runs_the_searches_of_its_offsets_once(monkeypatch):
    size = 7
    runs = []
    search = thesis_path._offset_searches

    def counted(offset, size):
        runs.append(offset)
        return search(offset, size)

    monkeypatch.setattr(thesis_path, "_offset_searches", counted)
    table = ThesisPathTable(size, torch.device("cpu"))
    unsearched = int((table.first == UNSEARCHED).sum())
    keys = torch.tensor([[9 * NUM_MOVES + 1, 9 * NUM_MOVES + 2], [20 * NUM_MOVES, 9 * NUM_MOVES + 1]])
    table.searched(keys)
    assert sorted(runs) == [9, 20]
    assert (table.first.view(-1, NUM_MOVES)[[9, 20]] != UNSEARCHED).all()  # all four sides of both offsets
    assert int((table.first == UNSEARCHED).sum()) == unsearched - 2 * NUM_MOVES  # and nothing else
    table.searched(keys)
    assert sorted(runs) == [9, 20]


def test_a_table_first_asked_for_inside_inference_mode_fills_on_outside_it():
    """One table serves the whole process, and the first to ask for it may be a search or an
    evaluation (inside inference mode); the training that follows fills it on."""
    thesis_path._table_on.cache_clear()
    keys = torch.arange(7 * 7 * NUM_MOVES)
    with torch.inference_mode():
        table = thesis_path.thesis_path_table(7).searched(keys[:9])
    table.searched(keys)
    fresh = ThesisPathTable(7, torch.device("cpu")).searched(keys)
    assert torch.equal(table.first, fresh.first) and torch.equal(table.touched, fresh.touched)
    assert thesis_path.thesis_path_table(7) is table
