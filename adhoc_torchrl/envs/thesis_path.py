"""The thesis code's path search for the teammate-aware rule, and its batched stand-in.

The thesis's aware predators take the first step of an A* search whose priority
is ``cost + distance from the start`` (the heuristic measures from the wrong end;
only the start's own neighbours are queued with ``1 + distance to the
destination``), with ties broken by the order of Python's binary heap (``heapq``,
entries compared by priority alone, neighbours pushed right, left, up, down).
Among equally short first steps it mostly takes the y step far from the
destination and the x step close to it, and about 1% of its first steps are not
on a shortest path at all (SPEC.md §2).

A heap's tie order cannot be replayed as a batched tensor computation at a cost
the planner can pay (thousands of sequential heap operations per search at
N = 20), so the batched rule reads the search from a table instead:

- ``first``: the search's first step for every destination offset and side of
  the prey, with the prey as the only obstacle (the destination is always next
  to the prey, so the prey is part of every search);
- ``touched``: every cell that search ever tested for an obstacle.

Where no teammate stands on a touched cell, the real search makes exactly the
same tests and gets the same answers, so the table's step is the thesis's step,
quirks included. Elsewhere the batched rule takes the table's step if it starts
a shortest path among the real obstacles, otherwise the first shortest step in
the team's cell order: the closest rule found that stays batched
(``bench/team_fidelity.py`` measures the agreement and the episode lengths).
"""
from __future__ import annotations

import heapq
from dataclasses import dataclass
from functools import lru_cache

import torch

from adhoc_torchrl.envs.torus import DELTAS, LEFT, RIGHT, UP, DOWN, NUM_MOVES

# The order in which the thesis code lists a cell's neighbours (+x, -x, +y, -y).
NEIGHBOUR_ORDER = (RIGHT, LEFT, UP, DOWN)


@dataclass(frozen=True)
class ThesisPathTable:
    """The prey-only search of one N x N torus, over relative cell ids ``dx * N + dy``.

    ``key = destination offset id * 4 + prey side`` (the prey stands at
    destination + ``DELTAS[side]``).
    """

    first: torch.Tensor  # [N*N * 4] int16 the first move, -1 where there is none
    touched: torch.Tensor  # [N*N * 4 * N*N] bool: cell c was tested by search ``key``, at key * N*N + c


class _Entry:
    """A queued cell; compared by priority alone, as the thesis's nodes are."""

    __slots__ = ("priority", "cost", "cell", "first")

    def __init__(self, priority: int, cost: int, cell: tuple[int, int], first: int):
        self.priority, self.cost, self.cell, self.first = priority, cost, cell, first

    def __lt__(self, other: "_Entry") -> bool:
        return self.priority < other.priority


_STEPS = DELTAS.tolist()


def _moved(cell: tuple[int, int], action: int, size: int) -> tuple[int, int]:
    dx, dy = _STEPS[action]
    return ((cell[0] + dx) % size, (cell[1] + dy) % size)


def _search(target: tuple[int, int], prey: tuple[int, int], size: int) -> tuple[int, set[tuple[int, int]]]:
    """The thesis search from (0, 0) to ``target`` around ``prey``: (first move or -1, tested cells)."""

    def toroidal(a, b):
        dx, dy = abs(a[0] - b[0]), abs(a[1] - b[1])
        return min(dx, size - dx) + min(dy, size - dy)

    start = (0, 0)
    tested: set[tuple[int, int]] = set()

    def open_cell(cell) -> bool:
        tested.add(cell)
        return cell == target or cell not in (start, prey)

    queue = []
    for action in NEIGHBOUR_ORDER:
        cell = _moved(start, action, size)
        if open_cell(cell):
            queue.append(_Entry(1 + toroidal(cell, target), 1, cell, action))
    heapq.heapify(queue)
    closed = {start}
    while queue:
        entry = heapq.heappop(queue)
        if entry.cell in closed:
            continue
        closed.add(entry.cell)
        if entry.cell == target:
            return entry.first, tested
        for action in NEIGHBOUR_ORDER:
            cell = _moved(entry.cell, action, size)
            if open_cell(cell):
                heapq.heappush(queue, _Entry(entry.cost + 1 + toroidal(start, cell), entry.cost + 1, cell, entry.first))
    return -1, tested


@lru_cache(maxsize=None)
def _table(size: int) -> tuple[torch.Tensor, torch.Tensor]:
    cells = size * size
    first = torch.full((cells * NUM_MOVES,), -1, dtype=torch.int16)
    touched = torch.zeros(cells * NUM_MOVES, cells, dtype=torch.bool)
    for offset in range(1, cells):
        target = (offset // size, offset % size)
        for side in range(NUM_MOVES):
            prey = _moved(target, side, size)
            if prey == (0, 0):
                continue  # the predator would stand on the prey
            key = offset * NUM_MOVES + side
            first[key], tested = _search(target, prey, size)
            touched[key, [x * size + y for x, y in tested]] = True
    return first, touched.view(-1)


@lru_cache(maxsize=None)
def _table_on(size: int, device: torch.device) -> ThesisPathTable:
    first, touched = _table(size)
    return ThesisPathTable(first.to(device), touched.to(device))


def thesis_path_table(size: int, device: torch.device | str | None = None) -> ThesisPathTable:
    """The table of the ``size`` torus on ``device``: searched once per process (about
    2 s at N = 20, growing as N^4), copied once per device."""
    return _table_on(int(size), torch.device(device if device is not None else "cpu"))
