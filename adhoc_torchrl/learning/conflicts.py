"""Which entities of a proposed next state share a cell, and the repair that sends
them back: what keeps the world models' next states valid (five distinct cells)."""
from __future__ import annotations

import itertools

import torch

from adhoc_torchrl.envs.rules import NUM_ENTITIES


def clashes(cells: torch.Tensor) -> torch.Tensor:
    """Which entities share their cell with another: flat cell ids [..., 5] -> [..., 5] bool."""
    same = cells.unsqueeze(-1) == cells.unsqueeze(-2)  # [..., 5, 5]
    return same.sum(-1) > 1


_ENTITY_PAIRS = tuple(itertools.combinations(range(NUM_ENTITIES), 2))


def any_clash(cells: torch.Tensor) -> torch.Tensor:
    """Whether any two entities share a cell: flat cell ids [..., 5] -> [...] bool.

    ``clashes(cells).any(-1)``, as ten column comparisons: several times cheaper
    than the [..., 5, 5] table, and the sampler asks it of every simulated step.
    """
    clash = cells[..., 0] == cells[..., 1]
    for i, j in _ENTITY_PAIRS[1:]:
        clash |= cells[..., i] == cells[..., j]
    return clash


def resolve_conflicts(cells: torch.Tensor, proposed: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Send entities that would share a cell back to their current cell.

    cells, proposed: flat cell ids [..., 5] -> (valid next cells [..., 5],
    repaired [...] bool: whether anything had to be sent back). Sending one
    back can clash with an entity that moved into its cell, so it repeats;
    each round sends back at least one mover, and the current (valid) state
    is the fixed point, so five rounds suffice.
    """
    repaired = torch.zeros(proposed.shape[:-1], dtype=torch.bool, device=proposed.device)
    for _ in range(NUM_ENTITIES):
        clash = clashes(proposed)  # [..., 5]
        if not bool(clash.any()):
            break
        proposed = torch.where(clash, cells, proposed)
        repaired |= clash.any(-1)
    return proposed, repaired
