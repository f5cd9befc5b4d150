"""The thesis code's path search for the teammate-aware rule, and its batched stand-in.

The thesis's aware predators take the first step of an A* search whose priority
is ``cost + distance from the start`` (the heuristic measures from the wrong end;
only the start's own neighbours are queued with ``1 + distance to the
destination``), with ties broken by the order of Python's binary heap (``heapq``,
entries compared by priority alone, neighbours pushed right, left, up, down).
Among equally short first steps it mostly takes the y step far from the
destination and the x step close to it, and about 1% of its first steps are not
on a shortest path at all (docs/world.md).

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

The table holds a search per destination offset and prey side, 4 N^2 of them, each
visiting up to the whole torus: N^4 work (minutes at N = 50). So it is filled on
demand, an offset's four searches the first time a lookup asks for one of them, and
those four share their work: they make the same heap operations until one of them
tests its own prey's cell, and each goes on alone from a copy of the shared state
from that test on.
"""
from __future__ import annotations

import heapq
from dataclasses import dataclass, field
from functools import lru_cache

import torch

from adhoc_torchrl.envs.torus import DELTAS, DOWN, LEFT, NUM_MOVES, RIGHT, UP
from adhoc_torchrl.tables import cached_table

# The order in which the thesis code lists a cell's neighbours (+x, -x, +y, -y).
NEIGHBOUR_ORDER = (RIGHT, LEFT, UP, DOWN)
START = 0  # the searching predator's cell, (0, 0): cells are relative flat ids dx * N + dy
UNSEARCHED = -2  # ``first`` of a key whose search has not run yet (-1: it found no path)


class _Node(int):
    """A queued cell. Its value is its priority, so ``heapq`` compares nodes by priority
    alone (as the thesis's heap does) and in C; ``cost``, ``cell`` and ``first`` ride along."""


def _node(priority: int, cost: int, cell: int, first: int) -> _Node:
    node = _Node(priority)
    node.cost, node.cell, node.first = cost, cell, first
    return node


@lru_cache(maxsize=None)
def _geometry(size: int) -> tuple[tuple[tuple[int, ...], ...], tuple[int, ...]]:
    """Each relative cell's neighbours in ``NEIGHBOUR_ORDER``, and its toroidal distance
    from the start."""
    steps = [DELTAS[action].tolist() for action in NEIGHBOUR_ORDER]
    neighbours = tuple(
        tuple(((c // size + dx) % size) * size + (c % size + dy) % size for dx, dy in steps) for c in range(size * size)
    )
    from_start = tuple(min(c // size, size - c // size) + min(c % size, size - c % size) for c in range(size * size))
    return neighbours, from_start


@dataclass
class _Search:
    """A thesis search under way: its heap, closed and tested cells, and the neighbour
    tests left in the expansion at hand (cell, priority, cost, first move)."""

    queue: list = field(default_factory=list)
    closed: set = field(default_factory=lambda: {START})
    tested: set = field(default_factory=set)
    tests: list = field(default_factory=list)
    heapified: bool = False  # the start's neighbours are heapified at once, the later cells pushed one by one

    def copy(self) -> "_Search":
        return _Search(list(self.queue), set(self.closed), set(self.tested), list(self.tests), self.heapified)


def _run(search: _Search, target: int, prey: int | None, stop_before: set[int], size: int) -> tuple[int, int]:
    """Run ``search`` on (``prey`` blocked; None: no prey) until it reaches ``target``,
    runs dry, or is about to test a cell of ``stop_before``. -> ("found", first move or
    -1) or ("stopped", that cell)."""
    neighbours, from_start = _geometry(size)
    queue, closed, tested = search.queue, search.closed, search.tested
    push, pop = heapq.heappush, heapq.heappop
    while True:
        tests = search.tests
        while tests:
            cell, priority, cost, first = tests[-1]
            if cell in stop_before:
                return "stopped", cell
            tests.pop()
            tested.add(cell)
            if cell != START and cell != prey:  # the target is neither
                node = _node(priority, cost, cell, first)
                if search.heapified:
                    push(queue, node)
                else:
                    queue.append(node)
        if not search.heapified:
            heapq.heapify(queue)
            search.heapified = True
        if not queue:
            return "found", -1
        node = pop(queue)
        cell = node.cell
        if cell in closed:
            continue
        closed.add(cell)
        if cell == target:
            return "found", node.first
        cost, first = node.cost + 1, node.first
        search.tests = [(nxt, cost + from_start[nxt], cost, first) for nxt in reversed(neighbours[cell])]


def _offset_searches(offset: int, size: int) -> dict[int, tuple[int, set[int]]]:
    """The thesis searches from the start to relative cell ``offset``, one per side of the
    prey (``side: (first move or -1, tested cells)``), sides whose prey would stand on
    the start left out.

    The priority of the start's neighbours is ``1 + distance to the destination``;
    every later cell's is ``cost + distance from the start``.
    """
    neighbours, _ = _geometry(size)
    tx, ty = divmod(offset, size)

    def to_target(cell: int) -> int:
        dx, dy = abs(cell // size - tx), abs(cell % size - ty)
        return min(dx, size - dx) + min(dy, size - dy)

    preys = {}  # prey cell -> side
    for side in range(NUM_MOVES):
        dx, dy = DELTAS[side].tolist()
        prey = ((tx + dx) % size) * size + (ty + dy) % size
        if prey != START:
            preys[prey] = side
    shared = _Search(tests=[(cell, 1 + to_target(cell), 1, action)
                            for action, cell in reversed(list(zip(NEIGHBOUR_ORDER, neighbours[START])))])
    results = {}
    while True:
        outcome, value = _run(shared, offset, None, set(preys), size)
        if outcome == "found":  # no prey cell was tested: each side's search made these very steps
            return {**results, **{side: (value, shared.tested) for side in preys.values()}}
        side = preys.pop(value)
        alone = shared.copy()
        _, first = _run(alone, offset, value, set(), size)
        results[side] = (first, alone.tested)


class ThesisPathTable:
    """The prey-only searches of one N x N torus, over relative cell ids ``dx * N + dy``,
    filled on demand (``searched``).

    ``key = destination offset id * 4 + prey side`` (the prey stands at
    destination + ``DELTAS[side]``).
    """

    def __init__(self, size: int, device: torch.device):
        self.size = size
        cells = size * size
        offsets = torch.arange(cells).repeat_interleave(NUM_MOVES)
        sides = torch.arange(NUM_MOVES).repeat(cells)
        prey = torch.remainder(torch.stack((offsets // size, offsets % size), -1) + DELTAS[sides], size)
        # no search where the predator stands on its destination or the prey stands on it
        none = (offsets == START) | (prey[:, 0] * size + prey[:, 1] == START)
        # [N*N * 4] int16 the first move, -1 where there is none, UNSEARCHED before its search
        self.first = torch.where(none, -1, UNSEARCHED).to(device, torch.int16)
        # [N*N * 4 * N*N] bool: cell c was tested by search ``key``, at key * N*N + c
        self.touched = torch.zeros(cells * NUM_MOVES * cells, dtype=torch.bool, device=device)
        self._left = int((~none).sum())  # keys not searched yet

    def searched(self, keys: torch.Tensor) -> "ThesisPathTable":
        """The table with every search of ``keys`` (any shape) run: the offsets that any
        of them needs are searched now, all four sides at once."""
        if not self._left:
            return self
        missing = keys.reshape(-1)[self.first.index_select(0, keys.reshape(-1)) == UNSEARCHED]
        if not missing.numel():
            return self
        cells = self.size * self.size
        found, tested = [], []
        for offset in (missing // NUM_MOVES).unique().tolist():
            for side, (first, cells_tested) in _offset_searches(offset, self.size).items():
                key = offset * NUM_MOVES + side
                found.append((key, first))
                tested.extend(key * cells + cell for cell in cells_tested)
        device = self.first.device
        index, value = torch.tensor(found, dtype=torch.long).t()
        self.first[index.to(device)] = value.to(device, torch.int16)
        self.touched[torch.tensor(tested, dtype=torch.long, device=device)] = True
        self._left -= len(found)
        return self


@cached_table
def _table_on(size: int, device: torch.device) -> ThesisPathTable:
    return ThesisPathTable(size, device)


def thesis_path_table(size: int, device: torch.device | str | None = None) -> ThesisPathTable:
    """The table of the ``size`` torus on ``device``, one per pair; its searches run as
    lookups first need them (``ThesisPathTable.searched``)."""
    return _table_on(int(size), torch.device(device if device is not None else "cpu"))
