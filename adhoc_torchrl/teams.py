"""Hand-coded teammates as batched policies over the state.

A team is a function ``(positions[B, 5, 2], size, generator) -> actions[B, 4]``
giving every predator's action under that team's (homogeneous) rule; the ad hoc
env takes the teammates' entries from it. Random fallbacks draw from the
generator they are handed, so runs are reproducible.
"""
from __future__ import annotations

from functools import lru_cache
from typing import Callable

import torch

from adhoc_torchrl.torus import DOWN, LEFT, NUM_MOVES, RIGHT, STAY, UP, TorusTables, torus_tables
from adhoc_torchrl.paths import first_step_ids
from adhoc_torchrl.world import NUM_PREDATORS, PREY

# The move that undoes each move, and each axis's step the positive / negative way (x, y).
OPPOSITE = torch.tensor([DOWN, UP, RIGHT, LEFT, STAY])  # index 4 (not next to the prey): stay
AXIS_POSITIVE = torch.tensor([RIGHT, UP])
AXIS_NEGATIVE = torch.tensor([LEFT, DOWN])

TeamPolicy = Callable[[torch.Tensor, int, "torch.Generator | None"], torch.Tensor]


def _random_moves(batch: int, device, generator: torch.Generator | None) -> torch.Tensor:
    """A uniform fallback move per predator, entity-major: [4, B]."""
    return torch.randint(NUM_MOVES, (batch, NUM_PREDATORS), generator=generator, device=device).t()


def _toward_prey(predators: torch.Tensor, around: torch.Tensor, tables: TorusTables) -> tuple[torch.Tensor, torch.Tensor]:
    """Which predators stand next to the prey, and the move into it.

    predators [4, B] and around [4, B] (the prey's neighbours in action order),
    flat ids -> (adjacent [4, B], action [4, B]). Standing on the prey's ``a``
    neighbour, the move into the prey is ``a``'s opposite.
    """
    hits = around.unsqueeze(1) == predators.unsqueeze(0)  # [4 cells, 4 pred, B]
    cell = torch.where(hits, tables.directions.view(-1, 1, 1), NUM_MOVES).amin(0)  # [4 pred, B]; 4 = not adjacent
    into = OPPOSITE.to(cell.device).index_select(0, cell.reshape(-1).long()).view(cell.shape)
    return cell < NUM_MOVES, into


def _taken(cells: torch.Tensor, ids: torch.Tensor) -> torch.Tensor:
    """Whether an entity stands on each cell: cells [K, B], ids [5, B] -> [K, B]."""
    return (ids.unsqueeze(1) == cells.unsqueeze(0)).amax(0)


def _first_min(values: torch.Tensor, tables: TorusTables) -> tuple[torch.Tensor, torch.Tensor]:
    """Minimum over dim 0 (size 4) and its first index: int16 [4, ...] -> ([...], [...]).

    The index rides in the low bits of the key, because ``argmin`` over a
    non-innermost dim is two orders of magnitude slower than ``amin`` here.
    """
    key = (values * 4 + tables.directions.view(-1, *([1] * (values.dim() - 1)))).amin(0)
    return key >> 2, (key & 3).long()


@lru_cache(maxsize=None)
def _greedy_choices(size: int, device: torch.device) -> tuple[torch.Tensor, torch.Tensor]:
    """The greedy rule's first and second move from cell ``a`` toward cell ``b``, at
    ``a * N*N + b``: the axis with the larger gap first (ties: y), an axis only when
    it is off by a non-zero, non-half-way amount; STAY marks no option (the mover's
    own cell is always taken, so a STAY option is never chosen). Two int8 tables of
    N^4 entries (0.3 MB at N = 20)."""
    tables = torus_tables(size)
    src = tables.coords.unsqueeze(1)  # [N*N, 1, 2]
    forward = torch.remainder(tables.coords.unsqueeze(0) - src, size)  # [N*N src, N*N dst, 2]
    gap = torch.minimum(forward, size - forward)
    axis_action = torch.where(2 * forward < size, AXIS_POSITIVE, AXIS_NEGATIVE)
    axis_action = axis_action.masked_fill((forward == 0) | (2 * forward == size), STAY)
    x_first = gap[..., 0] > gap[..., 1]
    first = torch.where(x_first, axis_action[..., 0], axis_action[..., 1])
    second = torch.where(x_first, axis_action[..., 1], axis_action[..., 0])
    return first.reshape(-1).to(device, torch.int8), second.reshape(-1).to(device, torch.int8)


def greedy(positions: torch.Tensor, size: int, generator: torch.Generator | None = None) -> torch.Tensor:
    """Greedy predators (SPEC.md §2): head for the nearest free cell next to the prey."""
    tables = torus_tables(size, positions.device)
    batch = positions.shape[0]
    random = _random_moves(batch, positions.device, generator)  # [4, B]
    ids = tables.entity_ids(positions)  # [5, B]
    predators = ids[PREY + 1 :]  # [4, B]

    around = tables.around(ids[PREY])  # [4 cells, B]
    adjacent, toward_prey = _toward_prey(predators, around, tables)
    cell_taken = _taken(around, ids)  # [4 cells, B]
    dist = tables.dist(around.unsqueeze(1), predators.unsqueeze(0))  # [4 cells, 4 pred, B]
    dist = dist.masked_fill(cell_taken.unsqueeze(1), 4 * size)
    any_free = ~cell_taken.amin(0)  # [B]
    target = around.gather(0, _first_min(dist, tables)[1])  # [4 pred, B]

    first_table, second_table = _greedy_choices(size, positions.device)
    pair = (predators * (size * size) + target).reshape(-1)
    first = first_table.index_select(0, pair).view(predators.shape)
    second = second_table.index_select(0, pair).view(predators.shape)
    chosen = torch.where(
        _taken(tables.step(predators, first), ids),
        torch.where(_taken(tables.step(predators, second), ids), random, second),
        first,
    )
    return torch.where(adjacent, toward_prey, torch.where(any_free, chosen, random)).t()


def _assign(predators: torch.Tensor, around: torch.Tensor, tables: TorusTables) -> torch.Tensor:
    """Repeatedly the predator whose nearest remaining prey-neighbour cell is
    farthest (ties: lower index) takes that cell (ties: direction order).

    predators [4, B], around [4 cells, B] flat ids -> cell index [4, B].
    """
    dist = tables.dist(around.unsqueeze(1), predators.unsqueeze(0))  # [4 cells, 4 pred, B]
    big = 4 * tables.size + 1
    slots = tables.directions.unsqueeze(1)  # [4, 1]: predator or cell index
    destination = torch.zeros_like(predators)
    for _ in range(NUM_PREDATORS):
        nearest_dist, nearest_cell = _first_min(dist, tables)  # [4 pred, B]; an assigned predator's is `big`
        # the farthest first, ties to the lower index: the first minimum of the negation
        _, predator = _first_min(nearest_dist.masked_fill(nearest_dist >= big, -1).neg(), tables)
        predator = predator.unsqueeze(0)  # [1, B]
        cell = nearest_cell.gather(0, predator)  # [1, B]
        chosen = slots == predator  # [4 pred, B]
        destination = torch.where(chosen, cell, destination)
        dist = dist.masked_fill(chosen.unsqueeze(0) | (slots == cell).unsqueeze(1), big)
    return destination


def aware(positions: torch.Tensor, size: int, generator: torch.Generator | None = None) -> torch.Tensor:
    """Teammate-aware predators (SPEC.md §2): assigned destinations, shortest paths."""
    tables = torus_tables(size, positions.device)
    random = _random_moves(positions.shape[0], positions.device, generator)  # [4, B]
    ids = tables.entity_ids(positions)  # [5, B]
    predators = ids[PREY + 1 :]
    around = tables.around(ids[PREY])  # [4 cells, B]
    dest = around.gather(0, _assign(predators, around, tables))  # [4, B]
    _, toward_prey = _toward_prey(predators, around, tables)
    path_action, found = first_step_ids(ids, dest, tables)
    return torch.where(predators == dest, toward_prey, torch.where(found, path_action, random)).t()


TEAMS: dict[str, TeamPolicy] = {"greedy": greedy, "aware": aware}


def make_team(name: str) -> TeamPolicy:
    if name not in TEAMS:
        raise ValueError(f"team {name!r} is unknown: choose one of {', '.join(TEAMS)}")
    return TEAMS[name]
