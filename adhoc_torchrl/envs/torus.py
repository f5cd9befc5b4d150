"""Geometry of the N x N torus: directions, wrapping, offsets and distances.

Cells are ``(x, y)`` integer pairs in ``[0, N)``. The action index order is fixed
and shared by every part of the library (env, teams, features, planner).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import torch

from adhoc_torchrl.tables import cached_table
UP, DOWN, LEFT, RIGHT, STAY = 0, 1, 2, 3, 4
ACTION_NAMES = ("up", "down", "left", "right", "stay")
NUM_MOVES = 4  # a predator's actions: up, down, left, right

# DELTAS[a] is the (dx, dy) displacement of action a; "up" increases y.
DELTAS = torch.tensor([[0, 1], [0, -1], [-1, 0], [1, 0], [0, 0]], dtype=torch.long)


@cached_table
def _deltas_on(device: torch.device) -> torch.Tensor:
    return DELTAS.to(device)


def deltas(device: torch.device | str | None = None) -> torch.Tensor:
    """The [5, 2] displacement table on ``device`` (copied there once)."""
    return DELTAS if device is None else _deltas_on(torch.device(device))


def signed_offset(src: torch.Tensor, dst: torch.Tensor, size: int) -> torch.Tensor:
    """Shortest signed offset from ``src`` to ``dst`` per axis, in ``[-(N-1)//2, N//2]``.

    On an even torus the half-way offset is reported as ``+N/2``. Coordinates lie
    in ``[0, N)``, so a table over the raw difference replaces the (slow) integer
    remainder.
    """
    gap = dst - src + (size - 1)  # in [0, 2N - 2]
    return torus_tables(size, gap.device).offsets.index_select(0, gap.reshape(-1)).view(gap.shape)


def axis_distance(src: torch.Tensor, dst: torch.Tensor, size: int) -> torch.Tensor:
    """Per-axis toroidal distance ``min(d, N - d)``."""
    forward = torch.remainder(dst - src, size)
    return torch.minimum(forward, size - forward)


def manhattan(src: torch.Tensor, dst: torch.Tensor, size: int) -> torch.Tensor:
    """Toroidal Manhattan distance over the last dimension (x, y)."""
    return axis_distance(src, dst, size).sum(-1)


@dataclass(frozen=True)
class TorusTables:
    """Lookup tables of one N x N torus on one device, over flat cell ids ``x * N + y``.

    A batched step is a few dozen tiny tensor ops, so each op saved counts more than
    the arithmetic inside it: one ``index_select`` into a table replaces the
    add-then-wrap of a move or the four ops of a toroidal distance.
    """

    size: int
    weights: torch.Tensor  # [2] (N, 1): cell id = (x, y) . weights
    coords: torch.Tensor  # [N*N, 2] the (x, y) of each cell id
    moves: torch.Tensor  # [N*N * 5] the cell reached from cell c by action a, at c * 5 + a
    directions: torch.Tensor  # [4] int16 the four moves 0..3 (int16 to index int16 keys and masks)
    coords16: torch.Tensor  # [2, N*N] int16 x and y of each cell id
    offsets: torch.Tensor  # [2N - 1] the signed shortest offset of a raw difference d, at d + N - 1

    def ids(self, cells: torch.Tensor) -> torch.Tensor:
        """[..., 2] (x, y) -> [...] flat ids."""
        return (cells * self.weights).sum(-1)

    def entity_ids(self, positions: torch.Tensor) -> torch.Tensor:
        """[B, E, 2] positions -> [E, B] contiguous flat ids, entity-major.

        Entity-major rows keep the batched per-entity ops on contiguous [B] rows,
        several times cheaper than strided [B, E] columns.
        """
        return self.ids(positions).t().contiguous()

    def cells(self, ids: torch.Tensor) -> torch.Tensor:
        """[...] flat ids -> [..., 2] (x, y)."""
        return self.coords.index_select(0, ids.reshape(-1)).view(*ids.shape, 2)

    def x16(self, ids: torch.Tensor) -> torch.Tensor:
        """The int16 x coordinate of each flat id, same shape."""
        return self.coords16[0].index_select(0, ids.reshape(-1)).view(ids.shape)

    def y16(self, ids: torch.Tensor) -> torch.Tensor:
        """The int16 y coordinate of each flat id, same shape."""
        return self.coords16[1].index_select(0, ids.reshape(-1)).view(ids.shape)

    def step(self, ids: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """The cell each of ``ids`` reaches by ``actions`` (broadcast), same shape."""
        flat = ids * (NUM_MOVES + 1) + actions
        return self.moves.index_select(0, flat.reshape(-1)).view(flat.shape)

    def around(self, ids: torch.Tensor) -> torch.Tensor:
        """The four neighbours in action order, direction-major: [...] -> [4, ...]."""
        return self.step(ids.unsqueeze(0), self.directions.view(-1, *([1] * ids.dim())))

    @cached_property
    def distance(self) -> torch.Tensor:
        """[N*N * N*N] int16 toroidal Manhattan distance of (a, b) at a * N*N + b.

        2 N^4 bytes (0.3 MB at N = 20, 20 MB at N = 56), built on first use: the
        hand-coded teams need it, the env does not.
        """
        coords = self.coords.cpu()
        table = manhattan(coords.unsqueeze(1), coords.unsqueeze(0), self.size)  # [N*N, N*N]
        return table.reshape(-1).to(self.coords.device, torch.int16)

    def dist(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        """Toroidal Manhattan distance of flat ids ``a`` and ``b`` (broadcast), int16."""
        flat = a * (self.size * self.size) + b
        return self.distance.index_select(0, flat.reshape(-1)).view(flat.shape)

    @cached_property
    def offset_ids(self) -> torch.Tensor:
        """[N*N * N*N] int32 flat id of the offset ``b - a`` (each axis mod N) at
        a * N*N + b: the cell ``b`` as seen from ``a`` moved to (0, 0). 4 N^4 bytes,
        built on first use (the thesis path rule needs it)."""
        coords = self.coords.cpu()
        offset = torch.remainder(coords.unsqueeze(0) - coords.unsqueeze(1), self.size)  # [N*N a, N*N b, 2]
        return (offset[..., 0] * self.size + offset[..., 1]).reshape(-1).to(self.coords.device, torch.int32)

    def offset_id(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        """The flat id of ``b`` seen from ``a`` (broadcast), int32."""
        flat = a * (self.size * self.size) + b
        return self.offset_ids.index_select(0, flat.reshape(-1)).view(flat.shape)


@cached_table
def _tables_on(size: int, device: torch.device) -> TorusTables:
    """Build the tables of one torus. Each replaces arithmetic the rules would
    otherwise repeat on every call: ``moves`` the add-and-wrap of a move (one
    gather for ``step``), ``coords16`` the split of an id into x and y,
    ``offsets`` the signed shortest offset of a raw coordinate difference
    (which avoids an integer remainder, slow on these tiny tensors)."""
    n = size
    half = (n - 1) // 2
    ids = torch.arange(n * n)
    coords = torch.stack((ids // n, ids % n), dim=-1)  # [N*N, 2]
    reached = torch.remainder(coords.unsqueeze(1) + DELTAS, n)  # [N*N, 5, 2]
    moves = reached[..., 0] * n + reached[..., 1]
    return TorusTables(
        size=n,
        weights=torch.tensor([n, 1], device=device),
        coords=coords.to(device),
        moves=moves.reshape(-1).to(device),
        directions=torch.arange(NUM_MOVES, device=device, dtype=torch.int16),
        coords16=coords.t().contiguous().to(device, torch.int16),
        offsets=(torch.remainder(torch.arange(-(n - 1), n) + half, n) - half).to(device),
    )


def torus_tables(size: int, device: torch.device | str | None = None) -> TorusTables:
    """The lookup tables of the ``size`` torus on ``device``, built once per pair."""
    return _tables_on(int(size), torch.device(device if device is not None else "cpu"))
