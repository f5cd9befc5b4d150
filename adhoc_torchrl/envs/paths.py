"""First steps of shortest paths on the torus, every entity an obstacle, batched.

The teammate-aware rule needs, for each predator, the first step (in direction
order) of a shortest path to its destination. A full breadth-first search costs
an [N, N] field per predator; with only five entities on the board a much cheaper
certificate settles almost every case exactly, and the search runs only for the
predators it leaves open.

Why the predator's own cell can count as an obstacle: a neighbour on a shortest
path from the predator never needs to pass back through the predator, and every
other neighbour is longer either way, so the first step is unchanged.
"""
from __future__ import annotations

import torch

from adhoc_torchrl.envs.torus import NUM_MOVES, TorusTables, torus_tables
from adhoc_torchrl.envs.rules import PREY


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
    tables = torus_tables(size, positions.device)
    ids, dest = tables.entity_ids(positions), tables.entity_ids(destinations)
    return tuple(t.t() for t in _certify(ids[PREY + 1 :], ids.unsqueeze(1), dest, _action_order(tables), tables))


def _action_order(tables: TorusTables) -> torch.Tensor:
    """Preference keys [4 nbr, 1, 1] that break ties in action order."""
    return tables.directions.view(-1, 1, 1)


def _certify(
    predators: torch.Tensor, obstacles: torch.Tensor, dest: torch.Tensor, preference: torch.Tensor, tables: TorusTables
) -> tuple[torch.Tensor, ...]:
    """``certified_first_step`` on entity-major flat ids: predators [4, B], obstacles
    [5, P, B] (P = 1: the same for every predator, or 4: one set each), dest [4, B],
    preference [4 nbr, 4 pred, B] or broadcastable: distinct keys per predator whose
    smallest marks the neighbour taken among equally short ones, its low two bits
    the neighbour's index -> (action, found, settled) [4, B] each.

    The arithmetic runs in int16 on [5 obstacles, 4 neighbours, 4 predators, B]
    (B innermost, reductions over the outer dims), where it is several times
    cheaper than in int64.
    """
    size = tables.size
    big = 4 * size

    # torch.where is ~30x slower than integer arithmetic on these shapes, so the
    # wrap and the choice of direction use int16 sign masks (x >> 15 is -1 where x < 0).
    def wrap(d: torch.Tensor) -> torch.Tensor:  # (-N, N) -> [0, N)
        return d + ((d >> 15) & size)

    around = tables.around(predators)  # [4 nbr, 4 pred, B]
    nx, ny = tables.x16(around), tables.y16(around)
    forward_x = wrap(tables.x16(dest) - nx)  # [4, 4, B]
    forward_y = wrap(tables.y16(dest) - ny)
    reach_x = torch.minimum(forward_x, size - forward_x)  # per-axis distance
    reach_y = torch.minimum(forward_y, size - forward_y)

    # Obstacles in each neighbour's rectangle frame: u along x, v along y, [5 obst, 4, 4, B].
    def frame(obstacle: torch.Tensor, start: torch.Tensor, forward: torch.Tensor) -> torch.Tensor:
        rel = obstacle.unsqueeze(1) - start
        ahead, behind = wrap(rel), wrap(-rel)
        backward = (size - 2 * forward) >> 15  # -1 where the short way is negative
        return ahead ^ ((ahead ^ behind) & backward)

    u = frame(tables.x16(obstacles), nx, forward_x)
    v = frame(tables.y16(obstacles), ny, forward_y)
    x_then_y = ((v == 0) & (u <= reach_x)) | ((u == reach_x) & (v <= reach_y))
    y_then_x = ((u == 0) & (v <= reach_y)) | ((v == reach_y) & (u <= reach_x))
    free = ~((u == 0) & (v == 0)).amax(0)  # [4 nbr, 4 pred, B]
    certified = free & ~(x_then_y.amax(0) & y_then_x.amax(0))
    straight = ((reach_x == 0) | (reach_y == 0)) & (2 * reach_x != size) & (2 * reach_y != size)
    blocked = free & straight & ~certified

    lower = reach_x + reach_y  # m(n)
    upper = torch.where(certified, lower, big)
    detour = 2 if size % 2 == 0 else 1
    lower = torch.where(free, torch.where(blocked, lower + detour, lower), big)
    best = upper.amin(0)  # [4 pred, B]
    chosen = torch.where(upper == best, preference, torch.iinfo(torch.int16).max).amin(0)  # [4 pred, B]
    action = (chosen & 3).long()
    before = preference < chosen
    unbeaten = (lower >= best).amin(0) & ~(before & (lower == best)).amax(0)
    dest_taken = (obstacles == dest.unsqueeze(0)).amax(0)
    no_path = ~free.amax(0) | dest_taken
    found = ~no_path & (best < big)
    settled = no_path | (found & unbeaten)
    return action, found, settled


def first_step_on_shortest_path(
    positions: torch.Tensor, destinations: torch.Tensor, size: int
) -> tuple[torch.Tensor, torch.Tensor]:
    """First steps of shortest paths: positions [B, 5, 2], destinations [B, 4, 2] ->
    (action [B, 4], found [B, 4]); the certificate everywhere, the search only for
    the predators it leaves unsettled."""
    tables = torus_tables(size, positions.device)
    ids = tables.entity_ids(positions)
    action, found = first_step_ids(ids[PREY + 1 :], ids.unsqueeze(1), tables.entity_ids(destinations), tables)
    return action.t(), found.t()


def first_step_ids(
    predators: torch.Tensor,
    obstacles: torch.Tensor,
    dest: torch.Tensor,
    tables: TorusTables,
    preference: torch.Tensor | None = None,
) -> tuple[torch.Tensor, torch.Tensor]:
    """``first_step_on_shortest_path`` on entity-major flat ids: predators [4, B],
    obstacles [5, P, B], dest [4, B] -> [4, B] each; ties by ``preference`` (see
    ``_certify``), action order by default."""
    preference = _action_order(tables) if preference is None else preference
    action, found, settled = _certify(predators, obstacles, dest, preference, tables)
    unsettled = ~settled & (predators != dest)  # [4, B]
    searched, reached = _search(predators, obstacles, dest, preference, unsettled, tables)
    return torch.where(unsettled, searched, action), torch.where(unsettled, reached, found)


def breadth_first_step(
    positions: torch.Tensor, destinations: torch.Tensor, size: int
) -> tuple[torch.Tensor, torch.Tensor]:
    """First step of a shortest path from each predator to its destination cell.

    positions [B, 5, 2], destinations [B, 4, 2] -> (action [B, 4], found [B, 4]).
    Every entity is an obstacle. A breadth-first wave grows from each destination,
    one [N, N] field per (world, predator) searched; the first wave front that
    touches the predator's neighbour cells gives the step, the first such cell in
    direction order. Using the predator's own cell as an obstacle changes no
    shortest path from a neighbour on a shortest path, so this matches a search
    from the predator with only the others as obstacles. A predator on its
    destination is not searched (not found).
    """
    tables = torus_tables(size, positions.device)
    ids, dest = tables.entity_ids(positions), tables.entity_ids(destinations)
    predators = ids[PREY + 1 :]
    action, found = _search(predators, ids.unsqueeze(1), dest, _action_order(tables), predators != dest, tables)
    return action.t(), found.t()


def _search(
    predators: torch.Tensor,
    obstacles: torch.Tensor,
    dest: torch.Tensor,
    preference: torch.Tensor,
    wanted: torch.Tensor,
    tables: TorusTables,
) -> tuple[torch.Tensor, torch.Tensor]:
    """``breadth_first_step`` on entity-major flat ids (shapes as in ``_certify``) for
    the predators ``wanted`` ([4, B] bool) -> (action [4, B], found [4, B]); the
    others come back 0, not found.

    A field leaves the batch as soon as it is settled (reached, or grown as far as
    it can), so the long waves of a few far predators run on small tensors.
    """
    size, device = tables.size, predators.device
    action = torch.zeros(wanted.shape, dtype=torch.long, device=device).view(-1)
    found = torch.zeros(wanted.shape, dtype=torch.bool, device=device).view(-1)
    predator, world = wanted.nonzero(as_tuple=True)  # [M] each: the fields to grow
    board = predator * wanted.shape[1] + world  # [M] flat (predator, world) ids
    if board.numel():
        per_predator = obstacles.expand(-1, *wanted.shape).reshape(obstacles.shape[0], -1)  # [5, 4*B]
        keys = preference.expand(-1, *wanted.shape).reshape(NUM_MOVES, -1).index_select(1, board).t()  # [M, 4]
        free = torch.ones(board.shape[0], size * size, dtype=torch.bool, device=device)
        free = free.scatter_(1, per_predator.index_select(1, board).t(), False).view(-1, size, size)  # [M, N, N]
        reach = torch.zeros(board.shape[0], size * size, dtype=torch.bool, device=device)
        reach = reach.scatter_(1, dest.view(-1, 1).index_select(0, board), True).view(-1, size, size)
        reach &= free  # an occupied destination is unreachable
        around = tables.around(predators.reshape(-1).index_select(0, board)).t()  # [M, 4]
        for _ in range(size * size):
            hits = torch.gather(reach.view(reach.shape[0], -1), 1, around)  # [M, 4]
            new = hits.any(-1)
            chosen = torch.where(hits[new], keys[new], torch.iinfo(torch.int16).max).amin(-1)
            action[board[new]] = (chosen & 3).long()
            found[board[new]] = True
            grown = reach | reach.roll(1, 1) | reach.roll(-1, 1) | reach.roll(1, 2) | reach.roll(-1, 2)
            grown &= free
            going = ~new & (grown != reach).flatten(1).any(-1)  # neither reached nor stuck
            if not bool(going.any()):
                break
            board, reach, free, around, keys = board[going], grown[going], free[going], around[going], keys[going]
    return action.view(wanted.shape), found.view(wanted.shape)
