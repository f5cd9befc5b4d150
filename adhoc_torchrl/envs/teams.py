"""Hand-coded teammates as batched policies over the state.

A team is a function ``(positions[B, 5, 2], size, generator) -> actions[B, 4]``
giving every predator's action under that team's (homogeneous) rule; the ad hoc
env takes the teammates' entries from it. Random fallbacks draw from the
generator they are handed, so runs are reproducible.

By default the rules are the thesis code's (docs/world.md, "Team options"), the
code that produced its table; each point where the thesis text differs is a
keyword option (``make_team`` and ``conf/team/*.yaml`` name them).

Both rules and their options stay in one module (past 250 lines): they share the
scan of the prey's cells, the first-minimum trick, the fallbacks and the tables.
"""
from __future__ import annotations

from typing import Callable, Sequence

import torch

from adhoc_torchrl.envs.torus import DOWN, LEFT, NUM_MOVES, RIGHT, STAY, UP, TorusTables, torus_tables
from adhoc_torchrl.envs.paths import first_step_ids
from adhoc_torchrl.envs.thesis_path import NEIGHBOUR_ORDER, thesis_path_table
from adhoc_torchrl.envs.rules import NUM_PREDATORS, PREY
from adhoc_torchrl.envs.options import HELD_DESTINATION, PATHS
from adhoc_torchrl.tables import cached_table

# The move that undoes each move, and each axis's step the positive / negative way (x, y).
OPPOSITE = torch.tensor([DOWN, UP, RIGHT, LEFT, STAY])  # index 4 (not next to the prey): stay
AXIS_POSITIVE = torch.tensor([RIGHT, UP])
AXIS_NEGATIVE = torch.tensor([LEFT, DOWN])

TeamPolicy = Callable[[torch.Tensor, int, "torch.Generator | None"], torch.Tensor]


@cached_table
def _opposite_on(device: torch.device) -> torch.Tensor:
    """``OPPOSITE`` on ``device``, copied there once (the teams run inside every search)."""
    return OPPOSITE.to(device)


@cached_table
def scan(cell_order: tuple[int, ...], device: torch.device) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The scan order as tensors [4] each: the move from the prey to each scanned
    cell, the move from each scanned cell back to the prey, each move's place in the scan."""
    order = torch.tensor(cell_order, device=device)
    place = torch.empty_like(order).scatter_(0, order, torch.arange(NUM_MOVES, device=device))
    return order, _opposite_on(device).index_select(0, order), place.to(torch.int16)


def prey_cells(prey: torch.Tensor, order: torch.Tensor, tables: TorusTables) -> torch.Tensor:
    """The prey's neighbour cells in scan order (``order``, from ``scan``): [B] -> [4 cells, B]."""
    return tables.step(prey.unsqueeze(0), order.view(-1, 1))


def _random_moves(batch: int, device, generator: torch.Generator | None) -> torch.Tensor:
    """A uniform fallback move per predator, entity-major: [4, B]."""
    return torch.randint(NUM_MOVES, (batch, NUM_PREDATORS), generator=generator, device=device).t()


def step_into_prey(predators: torch.Tensor, around: torch.Tensor, tables: TorusTables) -> tuple[torch.Tensor, torch.Tensor]:
    """Which predators stand next to the prey, and the move into it.

    predators [4, B] and around [4, B] (the prey's neighbours in action order),
    flat ids -> (adjacent [4, B], action [4, B]). Standing on the prey's ``a``
    neighbour, the move into the prey is ``a``'s opposite.
    """
    hits = around.unsqueeze(1) == predators.unsqueeze(0)  # [4 cells, 4 pred, B]
    cell = torch.where(hits, tables.directions.view(-1, 1, 1), NUM_MOVES).amin(0)  # [4 pred, B]; 4 = not adjacent
    into = _opposite_on(cell.device).index_select(0, cell.reshape(-1).long()).view(cell.shape)
    return cell < NUM_MOVES, into


def taken(cells: torch.Tensor, ids: torch.Tensor) -> torch.Tensor:
    """Whether an entity stands on each cell: cells [K, B], ids [5, B] -> [K, B]."""
    return (ids.unsqueeze(1) == cells.unsqueeze(0)).amax(0)


def first_min(values: torch.Tensor, tables: TorusTables) -> tuple[torch.Tensor, torch.Tensor]:
    """Minimum over dim 0 (size 4) and its first index: int16 [4, ...] -> ([...], [...]).

    The index rides in the low bits of the key, because ``argmin`` over a
    non-innermost dim is two orders of magnitude slower than ``amin`` here.
    """
    key = (values * 4 + tables.directions.view(-1, *([1] * (values.dim() - 1)))).amin(0)
    return key >> 2, (key & 3).long()


@cached_table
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


def greedy(
    positions: torch.Tensor,
    size: int,
    generator: torch.Generator | None = None,
    *,
    cell_order: Sequence[int] = NEIGHBOUR_ORDER,
) -> torch.Tensor:
    """Greedy predators (docs/world.md, "greedy"), each on its own:

    1. next to the prey: step into it (blocked unless the prey has moved away);
    2. else the target is the nearest of the prey's free neighbour cells, the
       first in ``cell_order`` among equally near ones; no free one: random;
    3. step along the axis with the larger gap to the target (ties: y), or along
       the other if that cell is taken; both taken (or no step on an axis that
       is aligned or exactly half-way round): random.

    Step 3 is read from two tables of first and second choices per (cell,
    target) pair (``_greedy_choices``), so the rule is a few gathers per step.
    """
    tables = torus_tables(size, positions.device)
    batch = positions.shape[0]
    random = _random_moves(batch, positions.device, generator)  # [4, B]
    ids = tables.entity_ids(positions)  # [5, B]
    predators = ids[PREY + 1 :]  # [4, B]

    adjacent, toward_prey = step_into_prey(predators, tables.around(ids[PREY]), tables)
    cells = prey_cells(ids[PREY], scan(tuple(cell_order), positions.device)[0], tables)  # [4 cells, B]
    cell_taken = taken(cells, ids)  # [4 cells, B]
    dist = tables.dist(cells.unsqueeze(1), predators.unsqueeze(0))  # [4 cells, 4 pred, B]
    dist = dist.masked_fill(cell_taken.unsqueeze(1), 4 * size)
    any_free = ~cell_taken.amin(0)  # [B]
    target = cells.gather(0, first_min(dist, tables)[1])  # [4 pred, B]

    first_table, second_table = _greedy_choices(size, positions.device)
    pair = (predators * (size * size) + target).reshape(-1)
    first = first_table.index_select(0, pair).view(predators.shape)
    second = second_table.index_select(0, pair).view(predators.shape)
    chosen = torch.where(
        taken(tables.step(predators, first), ids),
        torch.where(taken(tables.step(predators, second), ids), random, second),
        first,
    )
    return torch.where(adjacent, toward_prey, torch.where(any_free, chosen, random)).t()


def _assign(predators: torch.Tensor, cells: torch.Tensor, tables: TorusTables) -> torch.Tensor:
    """Repeatedly the predator whose nearest remaining prey-neighbour cell is
    farthest (ties: lower index) takes that cell (ties: the first in ``cells``).

    predators [4, B], cells [4 cells, B] flat ids -> cell index [4, B]. Four
    rounds over all worlds at once: a taken cell and a served predator are
    masked with a distance no real one reaches.
    """
    dist = tables.dist(cells.unsqueeze(1), predators.unsqueeze(0))  # [4 cells, 4 pred, B]
    big = 4 * tables.size + 1
    slots = tables.directions.unsqueeze(1)  # [4, 1]: predator or cell index
    destination = torch.zeros_like(predators)
    for _ in range(NUM_PREDATORS):
        nearest_dist, nearest_cell = first_min(dist, tables)  # [4 pred, B]; an assigned predator's is `big`
        # the farthest first, ties to the lower index: the first minimum of the negation
        _, predator = first_min(nearest_dist.masked_fill(nearest_dist >= big, -1).neg(), tables)
        predator = predator.unsqueeze(0)  # [1, B]
        cell = nearest_cell.gather(0, predator)  # [1, B]
        chosen = slots == predator  # [4 pred, B]
        destination = torch.where(chosen, cell, destination)
        dist = dist.masked_fill(chosen.unsqueeze(0) | (slots == cell).unsqueeze(1), big)
    return destination


def aware(
    positions: torch.Tensor,
    size: int,
    generator: torch.Generator | None = None,
    *,
    cell_order: Sequence[int] = NEIGHBOUR_ORDER,
    held_destination: str = HELD_DESTINATION[0],
    path: str = PATHS[0],
) -> torch.Tensor:
    """Teammate-aware predators (docs/world.md, "aware"), as a team:

    1. the four cells around the prey are handed out one at a time: every
       unassigned predator's nearest remaining cell is found, and the predator
       whose nearest cell is farthest takes it (ties: lower index; cells in
       ``cell_order``), so the worst-placed predator is served first;
    2. a predator on its cell steps into the prey;
    3. otherwise it takes the first step of a path to its cell around every
       other entity; no path at all: a random move.

    ``held_destination``: a destination another predator stands on is approached
    as if free (``approach``, the thesis code: whoever holds it is no obstacle) or
    makes a random move (``random``). ``path``: the thesis code's path choice
    (``thesis``, see ``thesis_path``) or a shortest path, ties in action order
    (``shortest``).
    """
    tables = torus_tables(size, positions.device)
    random = _random_moves(positions.shape[0], positions.device, generator)  # [4, B]
    ids = tables.entity_ids(positions)  # [5, B]
    predators = ids[PREY + 1 :]
    order, back, place = scan(tuple(cell_order), positions.device)
    cells = prey_cells(ids[PREY], order, tables)  # [4 cells, B]
    slot = _assign(predators, cells, tables)  # [4 pred, B]
    dest = cells.gather(0, slot)  # [4, B]
    _, toward_prey = step_into_prey(predators, tables.around(ids[PREY]), tables)
    obstacles = ids.unsqueeze(1)  # [5, 1, B]: the same for every predator
    if held_destination == "approach":  # the holder of a predator's destination stands in its own cell's stead
        obstacles = torch.where(obstacles == dest.unsqueeze(0), predators.unsqueeze(0), obstacles)  # [5, 4, B]
    elif held_destination != "random":
        raise ValueError(f"held_destination={held_destination!r} is invalid: choose one of {', '.join(HELD_DESTINATION)}")
    if path == "thesis":
        prey_side = back.index_select(0, slot.view(-1)).view(slot.shape)  # the prey's side of each destination
        step, found = _thesis_first_step(predators, obstacles, dest, prey_side, place, tables)
    elif path == "shortest":
        step, found = first_step_ids(predators, obstacles, dest, tables)
    else:
        raise ValueError(f"path={path!r} is invalid: choose one of {', '.join(PATHS)}")
    return torch.where(predators == dest, toward_prey, torch.where(found, step, random)).t()


def _thesis_first_step(
    predators: torch.Tensor,
    obstacles: torch.Tensor,
    dest: torch.Tensor,
    prey_side: torch.Tensor,
    place: torch.Tensor,
    tables: TorusTables,
) -> tuple[torch.Tensor, torch.Tensor]:
    """The thesis path rule's first step (``thesis_path``): predators, dest, prey_side
    (the prey's direction from the destination) [4, B], obstacles [5, P, B] ->
    (action [4, B], found [4, B]).

    The table's step where no other predator that is an obstacle stands on a
    cell its search tested; elsewhere the table's step if it starts a shortest
    path, else the first shortest step in the scan order (``place``: each move's place in it, ``scan``).
    """
    cells = tables.size * tables.size
    key = tables.offset_id(predators, dest) * NUM_MOVES + prey_side  # [4 pred, B]
    table = thesis_path_table(tables.size, predators.device).searched(key)
    prefer = table.first.index_select(0, key.view(-1)).view(key.shape)  # int16, -1: none
    # Predator j seen from predator i, at [j, i]: [4 mate, 4 pred, B].
    mates = tables.offset_id(predators.unsqueeze(0), predators.unsqueeze(1))
    tested = table.touched.index_select(0, (key.unsqueeze(0) * cells + mates).view(-1)).view(mates.shape)
    blocks = (obstacles.unsqueeze(1) == predators.view(1, NUM_PREDATORS, 1, -1)).amax(0)  # [4 mate, P, B]
    others = ~torch.eye(NUM_PREDATORS, dtype=torch.bool, device=predators.device).unsqueeze(-1)  # [4 mate, 4 pred, 1]
    exact = (prefer >= 0) & ~(tested & blocks & others).amax(0)
    # Ties among shortest first steps: the table's step, then the scan order ([4 nbr, 4 pred, B]).
    neighbour = tables.directions.view(-1, 1, 1)
    place = place.view(-1, 1, 1)
    demoted = (neighbour != prefer.unsqueeze(0)).to(torch.int16) * NUM_MOVES
    preference = (place + demoted) * NUM_MOVES + neighbour
    step, found = first_step_ids(predators, obstacles, dest, tables, preference)
    return torch.where(exact, prefer.long(), step), found | exact
