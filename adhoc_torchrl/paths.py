"""First steps of shortest paths on the torus, every entity an obstacle, batched.

The teammate-aware rule needs, for each predator, the first step (in direction
order) of a shortest path to its destination. A full breadth-first search costs
an [N, N] field per predator; with only five entities on the board a much cheaper
certificate settles almost every case exactly, and the search runs only on the
worlds it leaves open.

Why the predator's own cell can count as an obstacle: a neighbour on a shortest
path from the predator never needs to pass back through the predator, and every
other neighbour is longer either way, so the first step is unchanged.
"""
from __future__ import annotations

import torch

from adhoc_torchrl.torus import neighbours, occupied
from adhoc_torchrl.world import NUM_PREDATORS, PREY


def certified_first_step(
    positions: torch.Tensor, destinations: torch.Tensor, size: int
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The first step wherever an L-shaped path certifies it, without any search.

    positions [B, 5, 2], destinations [B, 4, 2] -> (action [B, 4], found [B, 4],
    settled [B, 4]). For each neighbour n of a predator the toroidal Manhattan
    distance m(n) to the destination is a lower bound on the path length. A free
    L-shaped path (x then y, or y then x) proves d(n) = m(n); an obstacle on a
    straight segment (one axis already aligned, no half-way tie) proves
    d(n) >= m(n) + 1, or m(n) + 2 on an even torus, where every path between two
    cells has the parity of m(n) (an odd torus is not bipartite: the long way
    round can cost a single extra step). The step is settled when the first neighbour in direction
    order with the smallest proven length cannot be beaten or preceded by any
    other neighbour's lower bound. ``found`` is False where no free neighbour
    exists or the destination is taken (no path).
    """
    big = 4 * size
    around = neighbours(positions[:, PREY + 1 :], size)  # [B, 4 pred, 4 nbr, 2]
    free = ~occupied(around.flatten(1, 2), positions).view(around.shape[:3])  # [B, 4, 4]
    forward = torch.remainder(destinations.unsqueeze(2) - around, size)  # [B, 4, 4, 2]
    sign = torch.where(2 * forward <= size, 1, -1)
    reach = torch.minimum(forward, size - forward)  # per-axis distance
    lower = reach.sum(-1)  # m(n)

    # Obstacles in each neighbour's rectangle frame: u along x, v along y.
    rel = positions[:, None, None] - around.unsqueeze(3)  # [B, 4, 4, 5, 2]
    frame = torch.remainder(sign.unsqueeze(3) * rel, size)
    u, v = frame[..., 0], frame[..., 1]
    ax, ay = reach[..., 0:1], reach[..., 1:2]  # [B, 4, 4, 1]
    x_then_y = ((v == 0) & (u <= ax)) | ((u == ax) & (v <= ay))
    y_then_x = ((u == 0) & (v <= ay)) | ((v == ay) & (u <= ax))
    certified = free & ~(x_then_y.any(-1) & y_then_x.any(-1))
    straight = (reach == 0).any(-1) & (2 * reach != size).all(-1)
    blocked = free & straight & ~certified

    upper = torch.where(certified, lower, big)
    detour = 2 if size % 2 == 0 else 1
    lower = torch.where(free, torch.where(blocked, lower + detour, lower), big)
    best = upper.min(-1, keepdim=True).values  # [B, 4, 1]
    action = (upper == best).to(torch.uint8).argmax(-1)  # first in direction order
    before = torch.arange(4, device=positions.device) < action.unsqueeze(-1)
    unbeaten = (lower >= best).all(-1) & ~(before & (lower == best)).any(-1)
    dest_free = ~occupied(destinations, positions)
    no_path = ~free.any(-1) | ~dest_free
    found = ~no_path & (best.squeeze(-1) < big)
    settled = no_path | (found & unbeaten)
    return action, found, settled


def first_step_on_shortest_path(
    positions: torch.Tensor, destinations: torch.Tensor, size: int
) -> tuple[torch.Tensor, torch.Tensor]:
    """The certificate everywhere, the search only in worlds it leaves unsettled."""
    action, found, settled = certified_first_step(positions, destinations, size)
    arrived = (positions[:, PREY + 1 :] == destinations).all(-1)
    open_worlds = (~settled & ~arrived).any(-1).nonzero().squeeze(-1)  # [K]
    if open_worlds.numel():
        searched, reached = breadth_first_step(positions[open_worlds], destinations[open_worlds], size)
        action[open_worlds] = searched
        found[open_worlds] = reached
    return action, found


def breadth_first_step(
    positions: torch.Tensor, destinations: torch.Tensor, size: int
) -> tuple[torch.Tensor, torch.Tensor]:
    """First step of a shortest path from each predator to its destination cell.

    positions [B, 5, 2], destinations [B, 4, 2] -> (action [B, 4], found [B, 4]).
    Every entity is an obstacle. A breadth-first wave grows from each destination
    (one [N, N] field per predator, all worlds at once); the first wave front that
    touches a predator's neighbour cells gives the step, the first such cell in
    direction order. Using the predator's own cell as an obstacle changes no
    shortest path from a neighbour on a shortest path, so this matches a search
    from the predator with only the others as obstacles.
    """
    batch, device = positions.shape[0], positions.device
    flat = positions[..., 0] * size + positions[..., 1]  # [B, 5]
    free = torch.ones(batch, size * size, dtype=torch.bool, device=device)
    free.scatter_(1, flat, False)
    free = free.view(batch, 1, size, size)

    dest_flat = destinations[..., 0] * size + destinations[..., 1]  # [B, 4]
    reach = torch.zeros(batch, NUM_PREDATORS, size * size, dtype=torch.bool, device=device)
    reach.scatter_(2, dest_flat.unsqueeze(-1), True)
    reach = reach.view(batch, NUM_PREDATORS, size, size) & free  # an occupied destination is unreachable

    around = neighbours(positions[:, PREY + 1 :], size)  # [B, 4, 4 dirs, 2]
    around_flat = around[..., 0] * size + around[..., 1]  # [B, 4, 4]
    action = torch.zeros(batch, NUM_PREDATORS, dtype=torch.long, device=device)
    found = torch.zeros(batch, NUM_PREDATORS, dtype=torch.bool, device=device)
    arrived = (positions[:, PREY + 1 :] == destinations).all(-1)  # nothing to search for
    for _ in range(size * size):
        hits = torch.gather(reach.view(batch, NUM_PREDATORS, -1), 2, around_flat)  # [B, 4, 4]
        new = hits.any(-1) & ~found
        action = torch.where(new, hits.to(torch.uint8).argmax(-1), action)
        found |= new
        if bool((found | arrived).all()):
            break
        grown = reach | reach.roll(1, 2) | reach.roll(-1, 2) | reach.roll(1, 3) | reach.roll(-1, 3)
        grown &= free
        if torch.equal(grown, reach):
            break
        reach = grown
    return action, found


