"""Geometry of the N x N torus: directions, wrapping, offsets and distances.

Cells are ``(x, y)`` integer pairs in ``[0, N)``. The action index order is fixed
and shared by every part of the library (env, teams, features, planner).
"""
from __future__ import annotations

from functools import lru_cache

import torch

UP, DOWN, LEFT, RIGHT, STAY = 0, 1, 2, 3, 4
ACTION_NAMES = ("up", "down", "left", "right", "stay")
NUM_MOVES = 4  # a predator's actions: up, down, left, right

# DELTAS[a] is the (dx, dy) displacement of action a; "up" increases y.
DELTAS = torch.tensor([[0, 1], [0, -1], [-1, 0], [1, 0], [0, 0]], dtype=torch.long)


@lru_cache(maxsize=None)
def _deltas_on(device: torch.device) -> torch.Tensor:
    return DELTAS.to(device)


def deltas(device: torch.device | str | None = None) -> torch.Tensor:
    """The [5, 2] displacement table on ``device`` (copied there once)."""
    return DELTAS if device is None else _deltas_on(torch.device(device))


def signed_offset(src: torch.Tensor, dst: torch.Tensor, size: int) -> torch.Tensor:
    """Shortest signed offset from ``src`` to ``dst`` per axis, in ``[-(N-1)//2, N//2]``.

    On an even torus the half-way offset is reported as ``+N/2``.
    """
    half = (size - 1) // 2
    return torch.remainder(dst - src + half, size) - half


def axis_distance(src: torch.Tensor, dst: torch.Tensor, size: int) -> torch.Tensor:
    """Per-axis toroidal distance ``min(d, N - d)``."""
    forward = torch.remainder(dst - src, size)
    return torch.minimum(forward, size - forward)


def manhattan(src: torch.Tensor, dst: torch.Tensor, size: int) -> torch.Tensor:
    """Toroidal Manhattan distance over the last dimension (x, y)."""
    return axis_distance(src, dst, size).sum(-1)


def neighbours(cells: torch.Tensor, size: int) -> torch.Tensor:
    """The four neighbour cells in action order: [..., 2] -> [..., 4, 2]."""
    return torch.remainder(cells.unsqueeze(-2) + deltas(cells.device)[:NUM_MOVES], size)


def occupied(cells: torch.Tensor, positions: torch.Tensor) -> torch.Tensor:
    """Whether each cell holds an entity.

    cells [B, K, 2], positions [B, E, 2] -> [B, K] bool.
    """
    return (cells.unsqueeze(-2) == positions.unsqueeze(-3)).all(-1).any(-1)


def direction_to_adjacent(src: torch.Tensor, dst: torch.Tensor, size: int) -> torch.Tensor:
    """Action index that moves ``src`` onto an adjacent ``dst`` ([..., 2] -> [...]).

    Only meaningful where the two cells are adjacent; elsewhere it returns UP.
    """
    hits = (neighbours(src, size) == dst.unsqueeze(-2)).all(-1)  # [..., 4]
    return hits.to(torch.uint8).argmax(-1)
