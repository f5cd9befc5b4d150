"""Hand-coded teammates as batched policies over the state.

A team is a function ``(positions[B, 5, 2], size, generator) -> actions[B, 4]``
giving every predator's action under that team's (homogeneous) rule; the ad hoc
env takes the teammates' entries from it. Random fallbacks draw from the
generator they are handed, so runs are reproducible.
"""
from __future__ import annotations

from typing import Callable

import torch

from adhoc_torchrl.torus import (
    LEFT,
    NUM_MOVES,
    RIGHT,
    UP,
    DOWN,
    axis_distance,
    deltas,
    direction_to_adjacent,
    manhattan,
    neighbours,
    occupied,
)
from adhoc_torchrl.paths import first_step_on_shortest_path
from adhoc_torchrl.world import NUM_PREDATORS, PREY

TeamPolicy = Callable[[torch.Tensor, int, "torch.Generator | None"], torch.Tensor]


def _random_moves(like: torch.Tensor, generator: torch.Generator | None) -> torch.Tensor:
    return torch.randint(NUM_MOVES, like.shape[:2], generator=generator, device=like.device)


def _axis_step(src: torch.Tensor, dst: torch.Tensor, size: int, positive: int, negative: int):
    """The step along one axis toward ``dst`` the shorter way round.

    src, dst [...] coordinates -> (action [...], has_step [...]). No step when the
    distance is zero or exactly half the world both ways.
    """
    forward = torch.remainder(dst - src, size)
    action = torch.where(2 * forward < size, positive, negative)
    has_step = (forward != 0) & (2 * forward != size)
    return action, has_step


def greedy(positions: torch.Tensor, size: int, generator: torch.Generator | None = None) -> torch.Tensor:
    """Greedy predators (SPEC.md §2): head for the nearest free cell next to the prey."""
    prey = positions[:, PREY]  # [B, 2]
    predators = positions[:, PREY + 1 :]  # [B, 4, 2]
    random = _random_moves(predators, generator)

    adjacent = manhattan(predators, prey.unsqueeze(1), size) == 1  # [B, 4]
    toward_prey = direction_to_adjacent(predators, prey.unsqueeze(1).expand_as(predators), size)

    cells = neighbours(prey, size)  # [B, 4 cells, 2]
    cell_taken = occupied(cells, positions)  # [B, 4 cells]
    dist = manhattan(predators.unsqueeze(2), cells.unsqueeze(1), size)  # [B, 4 pred, 4 cells]
    dist = dist.masked_fill(cell_taken.unsqueeze(1), torch.iinfo(dist.dtype).max)
    any_free = ~cell_taken.all(-1, keepdim=True)  # [B, 1]
    target = torch.gather(cells, 1, dist.argmin(-1).unsqueeze(-1).expand(-1, -1, 2))  # [B, 4, 2]

    gap = axis_distance(predators, target, size)  # [B, 4, 2]
    dx, dy = gap[..., 0], gap[..., 1]
    x_action, has_x = _axis_step(predators[..., 0], target[..., 0], size, RIGHT, LEFT)
    y_action, has_y = _axis_step(predators[..., 1], target[..., 1], size, UP, DOWN)
    step = deltas(positions.device)
    x_ok = has_x & ~occupied(torch.remainder(predators + step[x_action], size), positions)
    y_ok = has_y & ~occupied(torch.remainder(predators + step[y_action], size), positions)

    chosen = torch.where(
        x_ok & ((dx > dy) | ~y_ok),
        x_action,
        torch.where(y_ok & ((dx <= dy) | ~x_ok), y_action, random),
    )
    return torch.where(adjacent, toward_prey, torch.where(any_free, chosen, random))


def assign_destinations(positions: torch.Tensor, size: int) -> torch.Tensor:
    """Teammate-aware destination assignment: [B, 5, 2] -> cell index [B, 4] in 0..3.

    Repeatedly the predator whose nearest remaining prey-neighbour cell is
    farthest (ties: lower index) takes that cell (ties: direction order).
    """
    batch = positions.shape[0]
    cells = neighbours(positions[:, PREY], size)  # [B, 4, 2]
    dist = manhattan(positions[:, PREY + 1 :].unsqueeze(2), cells.unsqueeze(1), size)  # [B, 4 pred, 4 cells]
    big = 4 * size + 1
    destination = torch.empty(batch, NUM_PREDATORS, dtype=torch.long, device=positions.device)
    rows = torch.arange(batch, device=positions.device)
    for _ in range(NUM_PREDATORS):
        nearest_dist, nearest_cell = dist.min(-1)  # [B, 4]; an assigned predator's row is all `big`
        nearest_dist = nearest_dist.masked_fill(nearest_dist >= big, -1)
        predator = nearest_dist.argmax(-1)  # [B], first maximum = lower index
        cell = nearest_cell[rows, predator]
        destination[rows, predator] = cell
        dist[rows, predator] = big
        dist[rows, :, cell] = big
    return destination


def aware(positions: torch.Tensor, size: int, generator: torch.Generator | None = None) -> torch.Tensor:
    """Teammate-aware predators (SPEC.md §2): assigned destinations, shortest paths."""
    prey = positions[:, PREY]
    predators = positions[:, PREY + 1 :]
    random = _random_moves(predators, generator)
    cells = neighbours(prey, size)  # [B, 4, 2]
    dest = torch.gather(cells, 1, assign_destinations(positions, size).unsqueeze(-1).expand(-1, -1, 2))
    at_dest = (predators == dest).all(-1)
    toward_prey = direction_to_adjacent(predators, prey.unsqueeze(1).expand_as(predators), size)
    path_action, found = first_step_on_shortest_path(positions, dest, size)
    return torch.where(at_dest, toward_prey, torch.where(found, path_action, random))


TEAMS: dict[str, TeamPolicy] = {"greedy": greedy, "aware": aware}


def make_team(name: str) -> TeamPolicy:
    if name not in TEAMS:
        raise ValueError(f"team {name!r} is unknown: choose one of {', '.join(TEAMS)}")
    return TEAMS[name]
