"""The pursuit world's rules as batched tensor functions.

State layout, shared by the whole library: ``positions[B, 5, 2]`` holds the
``(x, y)`` cell of entity 0 (the prey) and entities 1..4 (predators 0..3;
predator 0 is the ad hoc agent). Flattened, it is the thesis's 10 world-model
state features in their order.
"""
from __future__ import annotations

from itertools import permutations

import torch

from adhoc_torchrl.envs.options import MAX_SIZE, MIN_SIZE
from adhoc_torchrl.envs.torus import NUM_MOVES, TorusTables, torus_tables
from adhoc_torchrl.tables import cached_table

PREY = 0
NUM_PREDATORS = 4
NUM_ENTITIES = 1 + NUM_PREDATORS


def check_size(size: int) -> int:
    if isinstance(size, bool) or not isinstance(size, int) or not MIN_SIZE <= size <= MAX_SIZE:
        raise ValueError(f"world size {size!r} is invalid: must be an integer >= {MIN_SIZE} and <= {MAX_SIZE}")
    return size


SAMPLER_FLOATS = 1 << 22  # the most random scores the start-state sampler holds at once (16 MB)


def sample_start_positions(
    batch: int, size: int, generator: torch.Generator | None = None, device=None
) -> torch.Tensor:
    """Five distinct cells drawn uniformly at random: [batch, 5, 2].

    Each world's five cells are those with the lowest of N^2 uniform scores. The scores
    are drawn a block of worlds at a time, at most ``SAMPLER_FLOATS`` of them held at
    once: on the CPU the generator yields the same numbers in blocks as in one draw, so
    the cells are the same for any batch.
    """
    cells = size * size
    rows = max(1, SAMPLER_FLOATS // cells)  # worlds per block
    blocks = [
        torch.rand(min(rows, batch - start), cells, generator=generator, device=device).argsort(dim=-1)[:, :NUM_ENTITIES]
        for start in range(0, batch, rows)
    ]
    ids = torch.cat(blocks) if blocks else torch.empty((0, NUM_ENTITIES), dtype=torch.long, device=device)  # [B, 5]
    return torch.stack((ids // size, ids % size), dim=-1)


def captured(positions: torch.Tensor, size: int) -> torch.Tensor:
    """Capture: all four cells around the prey hold predators. [B, 5, 2] -> [B]."""
    tables = torus_tables(size, positions.device)
    return captured_ids(tables.entity_ids(positions), tables)


def captured_ids(ids: torch.Tensor, tables: TorusTables) -> torch.Tensor:
    """``captured`` on entity-major flat cell ids [5, B] -> [B]."""
    around_prey = tables.around(ids[PREY])  # [4, B]
    hit = around_prey.unsqueeze(1) == ids[PREY + 1 :].unsqueeze(0)  # [4 cells, 4 predators, B]
    return hit.amax(1).amin(0)


def apply_moves(
    positions: torch.Tensor, moves: torch.Tensor, order: torch.Tensor, size: int
) -> torch.Tensor:
    """Apply every entity's move one at a time in ``order``.

    positions [B, 5, 2], moves [B, 5] (action indices, 4 = stay), order [B, 5]
    (a permutation of the entities per world). An entity moves to its target cell
    if no entity stands there at that moment, else it stays.
    """
    tables = torus_tables(size, positions.device)
    next_ids = apply_moves_ids(tables.entity_ids(positions), moves.t(), order.t(), tables)
    return tables.cells(next_ids.t())


def apply_moves_ids(ids: torch.Tensor, moves: torch.Tensor, order: torch.Tensor, tables: TorusTables) -> torch.Tensor:
    """``apply_moves`` on entity-major tensors: ids, moves, order [5, B] -> ids [5, B].

    Entity-major rows keep every per-turn op on contiguous [B] rows (several
    times cheaper than [B, 5] columns). The entities are put in turn order once,
    so turn ``t`` is row ``t``; the loop runs over the five turns of a step,
    never over worlds. An entity's own cell blocks only its "stay", which keeps
    it where it is either way.
    """
    cells = ids.gather(0, order)  # [5 turns, B]
    targets = tables.step(ids, moves).gather(0, order)
    for turn in range(NUM_ENTITIES):
        target = targets[turn]
        blocked = (cells == target).amax(0)
        cells[turn] = torch.where(blocked, cells[turn], target)
    return torch.empty_like(cells).scatter_(0, order, cells)  # back to entity order


@cached_table
def _orders(device: torch.device) -> torch.Tensor:
    """All 120 turn orders of the five entities: [120, 5]."""
    return torch.tensor(list(permutations(range(NUM_ENTITIES))), device=device)


def transition(
    positions: torch.Tensor,
    predator_actions: torch.Tensor,
    size: int,
    generator: torch.Generator | None = None,
    prey_can_stay: bool = True,
) -> tuple[torch.Tensor, torch.Tensor]:
    """One step of the true dynamics: sample the prey's move and the turn order.

    positions [B, 5, 2], predator_actions [B, 4] -> (next positions [B, 5, 2],
    captured [B]). One uniform draw per world picks both the prey's move and
    one of the 120 turn orders.
    """
    draw = torch.randint(outcome_count(prey_can_stay), (positions.shape[0],), generator=generator, device=positions.device)
    return step_by_draw(positions, predator_actions, draw, size, prey_can_stay)


def outcome_count(prey_can_stay: bool = True) -> int:
    """How many equally likely (prey move, turn order) pairs a step draws from: 600, or 480
    where the prey may not stay."""
    return (NUM_MOVES + int(prey_can_stay)) * len(_orders(torch.device("cpu")))


def transition_outcomes(
    positions: torch.Tensor, predator_actions: torch.Tensor, size: int, prey_can_stay: bool = True
) -> tuple[torch.Tensor, torch.Tensor]:
    """Every outcome ``transition`` can draw, each of probability 1 / M (M = ``outcome_count``):
    positions [B, 5, 2], predator_actions [B, 4] -> (next positions [B, M, 5, 2], captured [B, M])."""
    batch, outcomes = positions.shape[0], outcome_count(prey_can_stay)
    draw = torch.arange(outcomes, device=positions.device).repeat(batch)
    next_positions, captured = step_by_draw(positions.repeat_interleave(outcomes, 0),
                                             predator_actions.repeat_interleave(outcomes, 0), draw, size, prey_can_stay)
    return next_positions.view(batch, outcomes, NUM_ENTITIES, 2), captured.view(batch, outcomes)


def step_by_draw(
    positions: torch.Tensor, predator_actions: torch.Tensor, draw: torch.Tensor, size: int, prey_can_stay: bool
) -> tuple[torch.Tensor, torch.Tensor]:
    """The step that ``draw`` ([B], in [0, ``outcome_count``)) picks: the prey's move is
    ``draw`` modulo its move count, the turn order the quotient's."""
    tables = torus_tables(size, positions.device)
    prey_moves = NUM_MOVES + int(prey_can_stay)
    moves = torch.cat(((draw % prey_moves).unsqueeze(0), predator_actions.t().long()))  # [5, B]
    order = _orders(positions.device).index_select(0, draw // prey_moves).t()  # [5, B]
    next_ids = apply_moves_ids(tables.entity_ids(positions), moves, order, tables)
    return tables.cells(next_ids.t()), captured_ids(next_ids, tables)
