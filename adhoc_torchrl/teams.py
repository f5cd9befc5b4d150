"""Hand-coded teammates as batched policies over the state.

A team is a function ``(positions[B, 5, 2], size, generator) -> actions[B, 4]``
giving every predator's action under that team's (homogeneous) rule; the ad hoc
env takes the teammates' entries from it. Random fallbacks draw from the
generator they are handed, so runs are reproducible.
"""
from __future__ import annotations

from typing import Callable

import torch

from adhoc_torchrl.torus import DOWN, LEFT, NUM_MOVES, RIGHT, UP, cell_ids, deltas, manhattan, neighbours
from adhoc_torchrl.paths import first_step_on_shortest_path
from adhoc_torchrl.world import NUM_PREDATORS, PREY

# The move that undoes each move, and each axis's step the positive / negative way (x, y).
OPPOSITE = torch.tensor([DOWN, UP, RIGHT, LEFT])
AXIS_POSITIVE = torch.tensor([RIGHT, UP])
AXIS_NEGATIVE = torch.tensor([LEFT, DOWN])

TeamPolicy = Callable[[torch.Tensor, int, "torch.Generator | None"], torch.Tensor]


def _random_moves(like: torch.Tensor, generator: torch.Generator | None) -> torch.Tensor:
    return torch.randint(NUM_MOVES, like.shape[:2], generator=generator, device=like.device)


def _toward_prey(predators_ids: torch.Tensor, around_ids: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Which predators stand next to the prey, and the move into it.

    predators_ids [B, 4], around_ids [B, 4] (the prey's neighbours in action
    order) -> (adjacent [B, 4], action [B, 4]). Standing on the prey's ``a``
    neighbour, the move into the prey is ``a``'s opposite.
    """
    hits = predators_ids.unsqueeze(-1) == around_ids.unsqueeze(-2)  # [B, 4 pred, 4 cells]
    return hits.any(-1), OPPOSITE.to(hits.device)[hits.to(torch.uint8).argmax(-1)]


def greedy(positions: torch.Tensor, size: int, generator: torch.Generator | None = None) -> torch.Tensor:
    """Greedy predators (SPEC.md §2): head for the nearest free cell next to the prey."""
    prey = positions[:, PREY]  # [B, 2]
    predators = positions[:, PREY + 1 :]  # [B, 4, 2]
    random = _random_moves(predators, generator)
    ids = cell_ids(positions, size)  # [B, 5]

    cells = neighbours(prey, size)  # [B, 4 cells, 2]
    around = cell_ids(cells, size)
    adjacent, toward_prey = _toward_prey(ids[:, PREY + 1 :], around)
    cell_taken = (around.unsqueeze(-1) == ids.unsqueeze(1)).any(-1)  # [B, 4 cells]
    dist = manhattan(predators.unsqueeze(2), cells.unsqueeze(1), size)  # [B, 4 pred, 4 cells]
    dist = dist.masked_fill(cell_taken.unsqueeze(1), torch.iinfo(dist.dtype).max)
    any_free = ~cell_taken.all(-1, keepdim=True)  # [B, 1]
    target = torch.gather(cells, 1, dist.argmin(-1).unsqueeze(-1).expand(-1, -1, 2))  # [B, 4, 2]

    # Both axes at once: [..., 0] is x, [..., 1] is y.
    forward = torch.remainder(target - predators, size)  # [B, 4, 2]
    gap = torch.minimum(forward, size - forward)
    axis_action = torch.where(2 * forward < size, AXIS_POSITIVE.to(positions.device), AXIS_NEGATIVE.to(positions.device))
    step_cells = torch.remainder(predators.unsqueeze(2) + deltas(positions.device)[axis_action], size)  # [B, 4, 2 axes, 2]
    step_free = ~(cell_ids(step_cells, size).unsqueeze(-1) == ids[:, None, None, :]).any(-1)  # [B, 4, 2]
    ok = (forward != 0) & (2 * forward != size) & step_free  # an axis with a free step
    x_ok, y_ok = ok[..., 0], ok[..., 1]
    dx, dy = gap[..., 0], gap[..., 1]

    chosen = torch.where(
        x_ok & ((dx > dy) | ~y_ok),
        axis_action[..., 0],
        torch.where(y_ok & ((dx <= dy) | ~x_ok), axis_action[..., 1], random),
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
    _, toward_prey = _toward_prey(cell_ids(predators, size), cell_ids(cells, size))
    path_action, found = first_step_on_shortest_path(positions, dest, size)
    return torch.where(at_dest, toward_prey, torch.where(found, path_action, random))


TEAMS: dict[str, TeamPolicy] = {"greedy": greedy, "aware": aware}


def make_team(name: str) -> TeamPolicy:
    if name not in TEAMS:
        raise ValueError(f"team {name!r} is unknown: choose one of {', '.join(TEAMS)}")
    return TEAMS[name]
