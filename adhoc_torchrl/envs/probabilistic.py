"""The hand-coded teams whose moves are random: probabilistic destinations (the thesis
code's third team) and greedy-probabilistic (the pursuit code PLASTIC was measured with).

**Probabilistic destinations.** Each predator, on its own, with N the world size, D
its toroidal Manhattan distance to the prey and ``R = min(N // 2, D)``:

1. ``R == 1`` (next to the prey, or a 3x3 world): step toward the prey, the
   x axis first (``direction`` below): into it, blocked unless it moved away.
2. Else every *ring* ``d = 1 .. R - 1`` around the prey (the cells at distance
   exactly ``d`` from it, so rings nearer the prey than the predator) has
   weight ``exp(-d)``. On ring ``d``, a *destination* is a cell that is free
   and whose first step from the predator (``direction``) leads to a free
   cell; the ring's destinations share its weight in proportion to
   ``exp(-distance from the predator)``. Each destination's share goes to the
   move of its first step; the four sums, normalised, are the predator's
   move distribution (rings without a destination drop out).
3. No destination on any ring: uniform over the moves into free cells.

``direction(a -> b)``: along x toward b if its x differs and is not exactly
half-way round (the shorter way), else along y by the same rule, else none (b
is a itself, or exactly opposite on both axes), which never leads to a free
cell since a predator's own cell is taken.

**Greedy-probabilistic.** Each predator, on its own:

1. Its destination is the prey's cell if it stands next to the prey, else the
   nearest free cell next to the prey (scanned right, left, up, down: ties to
   the first), as the greedy team's.
2. Per axis, ``f`` and ``b`` are the steps to the destination the positive and
   the negative way round (``f = b = 0`` when aligned), ``m = min(f, b)``; every
   move into a teammate adds 3 to its direction's ``f`` or ``b``.
3. It moves along x with probability ``sigmoid(2 (m_x - m_y))`` (the longer gap
   likelier), and along an axis the positive way with probability
   ``sigmoid(2 (b - f))`` (the shorter way likelier). Aligned on an axis, it
   may still step off it, either way alike.
"""
from __future__ import annotations

import torch

from adhoc_torchrl.envs.rules import PREY
from adhoc_torchrl.envs.teams import first_min, prey_cells, scan, step_into_prey, taken
from adhoc_torchrl.envs.thesis_path import NEIGHBOUR_ORDER
from adhoc_torchrl.envs.torus import DOWN, LEFT, NUM_MOVES, RIGHT, STAY, UP, torus_tables
from adhoc_torchrl.tables import cached_table


def _direction(offset: torch.Tensor, size: int) -> torch.Tensor:
    """``direction`` of signed toroidal offsets [..., 2] (in [-(N-1)//2, N//2]) -> [...]
    moves (STAY: none)."""
    moves = []
    for axis, positive, negative in ((0, RIGHT, LEFT), (1, UP, DOWN)):
        gap = offset[..., axis]
        tie = (gap == 0) | (2 * gap == size)
        moves.append(torch.where(tie, STAY, torch.where(gap > 0, positive, negative)))
    return torch.where(moves[0] != STAY, moves[0], moves[1])


def _signed(offset_ids: torch.Tensor, size: int) -> torch.Tensor:
    """Flat ids of offsets (each axis mod N, ``TorusTables.offset_id``) -> signed offsets [..., 2]."""
    tables = torus_tables(size, offset_ids.device)
    return tables.offsets.index_select(0, (tables.cells(offset_ids.long()) + size - 1).reshape(-1)).view(
        *offset_ids.shape, 2)


@cached_table
def _ring_tables(size: int, device: torch.device) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """For every offset of the prey from a predator (flat offset id j), the rule on an
    empty world: ``weights[j, d - 1, a]``, the summed ``exp(-distance)`` of the ring-d
    cells whose first step is ``a``, ``counts[j, d - 1, a]`` how many they are, and
    ``shift[j]``, the least distance to any ring cell (the weights are ``exp(-(distance
    - shift))``, so they stay normal numbers). Rings 1 .. N // 2 - 1 (the farthest any
    predator uses): their cells are nearer than half-way round on both axes, so they
    are distinct and their plain |dx| + |dy| is their distance from the prey.
    ``probabilistic_probs`` then only takes out the cells teammates stand on or block."""
    reach = max(size // 2 - 1, 1)
    span = torch.arange(-reach, reach + 1)
    offsets = torch.cartesian_prod(span, span)  # [(2R+1)^2, 2] from the prey
    ring = offsets.abs().sum(-1)
    keep = (ring >= 1) & (ring <= size // 2 - 1)
    offsets, ring = offsets[keep], ring[keep]  # [K, 2], [K]
    to_prey = _signed(torch.arange(size * size), size)  # [N*N, 2]
    tables = torus_tables(size)
    to_cell = tables.offsets.index_select(0, (to_prey.unsqueeze(1) + offsets + size - 1).reshape(-1)).view(size * size, len(ring), 2)
    first = _direction(to_cell, size)  # [N*N, K]
    distance = to_cell.abs().sum(-1).double()  # [N*N, K]
    shift = distance.amin(-1, keepdim=True) if len(ring) else torch.zeros(size * size, 1, dtype=torch.float64)
    slot = (ring - 1) * NUM_MOVES + first  # [N*N, K]; STAY cells (no first step) go to a dropped slot
    slot = torch.where(first == STAY, reach * NUM_MOVES, slot)
    weights = torch.zeros(size * size, reach * NUM_MOVES + 1, dtype=torch.float64)
    weights.scatter_add_(1, slot, torch.exp(-(distance - shift)))
    counts = torch.zeros_like(weights).scatter_add_(1, slot, torch.ones_like(distance))
    view = lambda table: table[:, :-1].reshape(size * size, reach, NUM_MOVES).to(device)  # noqa: E731
    return view(weights), view(counts), shift.squeeze(-1).to(device)


@cached_table
def _teammates(device: torch.device) -> torch.Tensor:
    """[4, 3]: each predator's teammates."""
    return torch.tensor([[q for q in range(4) if q != p] for p in range(4)], device=device)


def probabilistic_probs(positions: torch.Tensor, size: int) -> torch.Tensor:
    """Every predator's move distribution under the rule above: [B, 5, 2] -> [B, 4, 4].

    From the empty world's ring sums (``_ring_tables``): each teammate standing on a
    ring cell takes that cell's weight out, a teammate next to the predator takes out
    every cell whose first step it blocks, and only rings nearer than the predator count.
    """
    tables = torus_tables(size, positions.device)
    batch, device = positions.shape[0], positions.device
    ids = tables.ids(positions)  # [B, 5]
    predators = ids[:, PREY + 1 :]  # [B, 4]
    weights, counts, shift = _ring_tables(size, device)
    reach = weights.shape[1]
    seen = tables.offset_id(predators, ids[:, PREY : PREY + 1]).long()  # [B, 4] the prey as each predator sees it
    weights, counts = weights[seen], counts[seen]  # [B, 4, rings, 4]

    # teammates on ring cells: [B, 4 predators, 3 teammates]
    others = predators[:, _teammates(device)]  # [B, 4, 3]
    ring = _signed(tables.offset_id(ids[:, PREY].view(-1, 1, 1), others), size).abs().sum(-1)  # [B, 4, 3]
    to_mate = _signed(tables.offset_id(predators.unsqueeze(-1), others), size)  # [B, 4, 3, 2]
    first = _direction(to_mate, size)
    on_ring = (ring >= 1) & (ring <= size // 2 - 1) & (first != STAY)
    slot = (ring - 1).clamp(0, reach - 1) * NUM_MOVES + first.clamp_max(NUM_MOVES - 1)  # [B, 4, 3] in (ring, move)
    taken_weight = torch.exp(-(to_mate.abs().sum(-1).double() - shift[seen].unsqueeze(-1))) * on_ring
    weights = weights.flatten(-2).scatter_add(-1, slot, -taken_weight).view_as(counts)  # [B, 4, rings, 4]
    counts = counts.flatten(-2).scatter_add(-1, slot, -on_ring.double()).view_as(weights)

    # blocked first steps, and only the rings nearer than the predator
    around = tables.step(predators.unsqueeze(-1), tables.directions.long())  # [B, 4, 4 moves]
    free = ~(around.unsqueeze(-1) == ids.view(batch, 1, 1, -1)).any(-1)  # [B, 4, 4]
    to_prey = _signed(seen, size)
    limit = to_prey.abs().sum(-1).clamp_max(size // 2)  # [B, 4]: min(N // 2, D)
    nearer = torch.arange(1, reach + 1, device=device) < limit.unsqueeze(-1)
    usable = (counts > 0.5) & free.unsqueeze(-2) & nearer.unsqueeze(-1)  # [B, 4, rings, 4]
    weights = torch.where(usable, weights.clamp_min(0.0), 0.0)
    per_ring = weights.sum(-1, keepdim=True)  # [B, 4, rings, 1]
    ring_weight = torch.exp(-torch.arange(1, reach + 1, device=device, dtype=torch.float64)).view(-1, 1)
    probs = (torch.where(per_ring > 0, weights / per_ring.clamp_min(1e-300), 0.0) * ring_weight).sum(-2)  # [B, 4, 4]

    probs = torch.where(probs.sum(-1, keepdim=True) > 0, probs, free.double())
    probs = probs / probs.sum(-1, keepdim=True).clamp_min(1e-300)
    near = limit == 1
    into_prey = torch.nn.functional.one_hot(_direction(to_prey, size).clamp_max(NUM_MOVES - 1), NUM_MOVES).double()
    return torch.where(near.unsqueeze(-1), into_prey, probs).float()


def greedy_probabilistic_probs(positions: torch.Tensor, size: int) -> torch.Tensor:
    """Every predator's move distribution under greedy-probabilistic: [B, 5, 2] -> [B, 4, 4]."""
    tables = torus_tables(size, positions.device)
    ids = tables.entity_ids(positions)  # [5, B]
    predators = ids[PREY + 1 :]  # [4, B]
    adjacent, _ = step_into_prey(predators, tables.around(ids[PREY]), tables)
    cells = prey_cells(ids[PREY], scan(NEIGHBOUR_ORDER, positions.device)[0], tables)  # [4 cells, B]
    dist = tables.dist(cells.unsqueeze(1), predators.unsqueeze(0)).masked_fill(taken(cells, ids).unsqueeze(1), 4 * size)
    target = torch.where(adjacent, ids[PREY], cells.gather(0, first_min(dist, tables)[1]))  # [4, B]

    gap = tables.cells(target) - tables.cells(predators)  # [4, B, 2]
    forward, backward = torch.remainder(gap, size), torch.remainder(-gap, size)
    shorter = torch.minimum(forward, backward)
    blocked = 3 * taken(tables.around(predators).flatten(0, 1), predators).view(NUM_MOVES, *predators.shape)  # [4 moves, 4, B]
    forward = forward + torch.stack((blocked[RIGHT], blocked[UP]), dim=-1)
    backward = backward + torch.stack((blocked[LEFT], blocked[DOWN]), dim=-1)
    along_x = torch.sigmoid(2.0 * (shorter[..., 0] - shorter[..., 1]))  # [4, B]
    positive = torch.sigmoid(2.0 * (backward - forward).float())  # [4, B, 2]: right, up
    probs = torch.empty(*predators.shape, NUM_MOVES, device=positions.device)  # [4, B, 4]
    probs[..., RIGHT], probs[..., LEFT] = along_x * positive[..., 0], along_x * (1 - positive[..., 0])
    probs[..., UP], probs[..., DOWN] = (1 - along_x) * positive[..., 1], (1 - along_x) * (1 - positive[..., 1])
    return probs.transpose(0, 1).contiguous()  # [B, 4, 4]


def _draw(probs: torch.Tensor, generator: torch.Generator | None) -> torch.Tensor:
    """One move per row of ``probs`` [B, 4, 4] -> [B, 4], by inverting the CDF."""
    u = torch.rand((*probs.shape[:-1], 1), generator=generator, device=probs.device)
    return (probs.cumsum(-1) < u).sum(-1).clamp_max(NUM_MOVES - 1)


def probabilistic(positions: torch.Tensor, size: int, generator: torch.Generator | None = None) -> torch.Tensor:
    """Probabilistic-destinations predators (module docstring): one move each, [B, 4]."""
    return _draw(probabilistic_probs(positions, size), generator)


def greedy_probabilistic(positions: torch.Tensor, size: int, generator: torch.Generator | None = None) -> torch.Tensor:
    """Greedy-probabilistic predators (module docstring): one move each, [B, 4]."""
    return _draw(greedy_probabilistic_probs(positions, size), generator)

