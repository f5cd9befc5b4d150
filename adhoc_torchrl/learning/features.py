"""What the learned models see of a state, and the targets they are trained on.

All functions are batched over any leading dimensions of ``positions[..., 5, 2]``
(entity 0 the prey, entities 1..4 predators 0..3) and return float tensors
ready for a network, except the integer targets.
"""
from __future__ import annotations

import torch
import torch.nn.functional as F

from adhoc_torchrl.envs.torus import NUM_MOVES, deltas, signed_offset
from adhoc_torchrl.envs.rules import NUM_ENTITIES, NUM_PREDATORS, PREY
from adhoc_torchrl.tables import cached_table

TEAMMATE_FEATURES = 8
# the thesis's 8, then each predator's distance to each cell around the prey (4 x 4), how
# many others are nearer to each cell than the viewer and how many as near (4 + 4), and
# which of the three others (nearest first) has a lower index (3)
TARGET_FEATURES = TEAMMATE_FEATURES + NUM_PREDATORS * NUM_MOVES + 2 * NUM_MOVES + (NUM_PREDATORS - 1)
TEAMMATE_INPUTS = {"thesis": TEAMMATE_FEATURES, "targets": TARGET_FEATURES}  # a predator view's width, by kind
STATE_FEATURES = 2 * NUM_ENTITIES
RELATIVE_STATE_FEATURES = 2 * NUM_PREDATORS
JOINT_ACTION_FEATURES = NUM_PREDATORS * NUM_MOVES
CAPTURE_FEATURES = 2 * NUM_PREDATORS
# a predator's own move, its offsets to the prey and to the three others, their moves
EGOCENTRIC_FEATURES = NUM_MOVES + 2 * NUM_PREDATORS + (NUM_PREDATORS - 1) * NUM_MOVES
DISPLACEMENTS = NUM_MOVES + 1  # up, down, left, right, stay: the rows of torus.DELTAS


@cached_table
def _others_on(device: torch.device) -> torch.Tensor:
    """[4, 3] long: for each predator, the other three in index order."""
    others = [[q for q in range(NUM_PREDATORS) if q != p] for p in range(NUM_PREDATORS)]
    return torch.tensor(others, device=device)


def predator_features(
    positions: torch.Tensor, size: int, viewers: slice = slice(None), inputs: str = "thesis"
) -> torch.Tensor:
    """Each predator's view of the state: [..., 5, 2] -> [..., 4, F] (or only the rows of
    ``viewers``, a slice of predators 0..3: -> [..., V, F]), F = ``TEAMMATE_INPUTS[inputs]``.

    ``thesis`` (§5.3.1): row p holds the signed toroidal offset from predator p to the
    prey, then to the other three predators nearest first (ties: lower index). Nothing in
    it names a predator, so relabelling teammates permutes rows and nothing else, which
    is what lets one network serve every (homogeneous) teammate.

    ``targets``: those 8, then what a rule that shares out the four cells around the prey
    reads (the aware team's): the distance from each predator (the viewer, then the others
    in the same order) to each cell (up, down, left, right of the prey), for each cell how
    many others are nearer to it than the viewer and how many as near, and for each other
    whether its index is below the viewer's (who wins a tie). All of it follows from the
    positions; spelt out, a small network learns such a rule from far fewer states.

    The planner asks this of every simulated step, so it is computed with the
    batch innermost (every op on contiguous rows, not on pairs) and the three
    others ordered by a three-element sorting network on packed integer keys
    (distance, index, offset) rather than by ``sort``: 1.7x faster, the same numbers.
    """
    leading, device = positions.shape[:-2], positions.device
    coords = positions.reshape(-1, NUM_ENTITIES, 2).permute(1, 2, 0).contiguous()  # [5, 2, M]
    others = _others_on(device)[viewers]  # [V, 3]
    seen = coords[PREY + 1 :][viewers]  # [V, 2, M]
    to_prey = signed_offset(seen, coords[PREY], size)  # [V, 2, M]
    targets = coords[PREY + 1 :].index_select(0, others.view(-1)).view(*others.shape, *coords.shape[1:])  # [V, 3, 2, M]
    to_others = signed_offset(seen.unsqueeze(1), targets, size)  # [V, 3, 2, M]

    bits = (2 * size).bit_length()  # an offset + N lies in [0, 2N]
    dx, dy = (to_others + size).unbind(2)  # [V, 3, M] each
    key = (((to_others.abs().sum(2) * NUM_PREDATORS + others.unsqueeze(-1)) << bits | dx) << bits) | dy
    k0, k1, k2 = key.unbind(1)  # keys are distinct: the index breaks distance ties
    low, high = torch.minimum(k0, k1), torch.maximum(k0, k1)
    middle, last = torch.minimum(high, k2), torch.maximum(high, k2)
    ordered = torch.stack((torch.minimum(low, middle), torch.maximum(low, middle), last), 1)  # [V, 3, M]
    field = (1 << bits) - 1
    nearest = torch.stack(((ordered >> bits) & field, ordered & field), 2) - size  # [V, 3, 2, M]
    parts = [to_prey, nearest.flatten(1, 2)]
    if inputs == "targets":
        viewer = torch.arange(NUM_PREDATORS, device=device)[viewers]  # [V]
        parts += _target_parts(to_prey, nearest, (ordered >> 2 * bits) % NUM_PREDATORS, viewer, size)
    elif inputs != "thesis":
        raise ValueError(f"teammate inputs {inputs!r} are unknown: choose one of {', '.join(TEAMMATE_INPUTS)}")
    features = torch.cat(parts, 1)  # [V, F, M]
    return features.permute(2, 0, 1).to(torch.float32, memory_format=torch.contiguous_format).view(
        *leading, -1, TEAMMATE_INPUTS[inputs])


def _target_parts(
    to_prey: torch.Tensor, nearest: torch.Tensor, nearest_index: torch.Tensor, viewer: torch.Tensor, size: int
) -> list[torch.Tensor]:
    """``targets``' 23 numbers after the thesis's 8 (``predator_features``), from the viewer's
    offset to the prey [V, 2, M], to the others nearest first [V, 3, 2, M], their indices
    [V, 3, M] and the viewer's [V]: -> [V, 16, M], [V, 4, M], [V, 4, M], [V, 3, M]."""
    from_viewer = torch.cat((torch.zeros_like(nearest[:, :1]), nearest), 1)  # [V, 4 pred, 2, M]
    cells = deltas(to_prey.device)[:NUM_MOVES].view(1, 1, NUM_MOVES, 2, 1)  # around the prey: prey + move
    to_cells = (to_prey.unsqueeze(1) - from_viewer).unsqueeze(2) + cells  # [V, 4 pred, 4 cell, 2, M], unwrapped
    wrapped = to_cells.remainder(size)
    distance = torch.minimum(wrapped, size - wrapped).sum(3)  # [V, 4 pred, 4 cell, M]
    own, rest = distance[:, :1], distance[:, 1:]
    nearer = (rest < own).sum(1)  # [V, 4 cell, M]
    as_near = (rest == own).sum(1)
    lower = nearest_index < viewer.view(-1, 1, 1)  # [V, 3, M]
    return [distance.flatten(1, 2), nearer, as_near, lower]


def teammate_features(positions: torch.Tensor, size: int, inputs: str = "thesis") -> torch.Tensor:
    """The views of teammates 1..3 (predators 1..3): [..., 5, 2] -> [..., 3, F]."""
    return predator_features(positions, size, slice(1, None), inputs)


def own_features(positions: torch.Tensor, size: int, inputs: str = "thesis") -> torch.Tensor:
    """Predator 0's view: [..., 5, 2] -> [..., F]."""
    return predator_features(positions, size, slice(0, 1), inputs).squeeze(-2)


def state_features(positions: torch.Tensor) -> torch.Tensor:
    """The world model's 10 state numbers (thesis §5.3.2): (x, y) of prey, then predators 0..3."""
    return positions.flatten(-2).float()


def relative_state_features(positions: torch.Tensor, size: int) -> torch.Tensor:
    """The world model's prey-centred state: [..., 5, 2] -> [..., 8], the signed toroidal
    offset from the prey to predators 0..3, in index order.

    A pursuit step moved by any vector on the torus moves its outcome by the same vector,
    so a state's displacements depend only on these offsets: a model that reads them
    learns one rule for every cell instead of one per cell, and never meets the seam
    where a coordinate wraps from N - 1 to 0.
    """
    return signed_offset(positions[..., PREY : PREY + 1, :], positions[..., PREY + 1 :, :], size).flatten(-2).float()


def egocentric_world_inputs(positions: torch.Tensor, joint_action: torch.Tensor, size: int) -> torch.Tensor:
    """Each entity's own view of a step: [..., 5, 2], [..., 4] -> [..., 5, 24], row e for entity e.

    - Row 0, the prey: its signed toroidal offsets to predators 0..3, then 16 zeros (8 + 16:
      the rows share one width). The prey's move is its own draw; the predators' moves
      change it only where they collide, which the settling of clashes takes care of, and a
      network of its own that also read them fitted the prey's noise.
    - Row 1 + p, predator p: its own move (one-hot), its offset to the prey, its offsets
      to the other three predators in index order, then their moves, one-hot in the same
      order (4 + 2 + 6 + 12).

    Where an entity ends up depends only on what stands around it and who moves where,
    not on where it is, and the rules treat every predator alike: a network that reads
    its row learns the predators' rule once (``networks.EntityMLP``) instead of once
    per predator and cell.
    """
    device = positions.device
    moves = F.one_hot(joint_action.long(), NUM_MOVES).float()  # [..., 4, 4]
    offsets = relative_state_features(positions, size)  # [..., 8]
    padding = offsets.new_zeros(offsets.shape[:-1] + (EGOCENTRIC_FEATURES - offsets.shape[-1],))  # [..., 16]
    prey_row = torch.cat((offsets, padding), dim=-1)  # [..., 24]
    others = _others_on(device)  # [4, 3]
    predators = positions[..., PREY + 1 :, :]  # [..., 4, 2]
    to_prey = signed_offset(predators, positions[..., PREY : PREY + 1, :], size)  # [..., 4, 2]
    to_others = signed_offset(predators.unsqueeze(-2), predators[..., others, :], size)  # [..., 4, 3, 2]
    predator_rows = torch.cat(
        (moves, to_prey.float(), to_others.flatten(-2).float(), moves[..., others, :].flatten(-2)), dim=-1
    )  # [..., 4, 24]
    return torch.cat((prey_row.unsqueeze(-2), predator_rows), dim=-2)


# the width of one network input row of each kind: one row per state (absolute, relative)
# or one per entity (egocentric)
WORLD_INPUTS = {
    "absolute": STATE_FEATURES + JOINT_ACTION_FEATURES,
    "relative": RELATIVE_STATE_FEATURES + JOINT_ACTION_FEATURES,
    "egocentric": EGOCENTRIC_FEATURES,
}


def world_inputs(kind: str, positions: torch.Tensor, joint_action: torch.Tensor, size: int) -> torch.Tensor:
    """A world model's network input: [..., 5, 2], [..., 4] -> [..., F] (``absolute``:
    the 10 coordinates, ``relative``: the predators' offsets from the prey, each then
    the one-hot joint action) or [..., 5, F] (``egocentric``), F = ``WORLD_INPUTS[kind]``."""
    if kind == "egocentric":
        return egocentric_world_inputs(positions, joint_action, size)
    state = state_features(positions) if kind == "absolute" else relative_state_features(positions, size)
    return torch.cat((state, joint_action_one_hot(joint_action)), dim=-1)


def joint_action_one_hot(joint_action: torch.Tensor) -> torch.Tensor:
    """One-hot joint action of the four predators: [..., 4] -> [..., 16]."""
    return F.one_hot(joint_action.long(), NUM_MOVES).flatten(-2).float()


def capture_features(positions: torch.Tensor, size: int) -> torch.Tensor:
    """Offsets of the predators from the prey, in a canonical order: [..., 5, 2] -> [..., 8].

    Whether a state is a capture does not depend on which predator stands
    where, so the offsets are sorted (by x, then y) and every capture is the
    same input vector, which the head can learn from the few captures seen.
    """
    offsets = signed_offset(positions[..., PREY : PREY + 1, :], positions[..., PREY + 1 :, :], size)  # [..., 4, 2]
    key = offsets[..., 0] * (2 * size + 1) + offsets[..., 1]  # [..., 4], orders by x then y
    order = key.argsort(dim=-1).unsqueeze(-1).expand_as(offsets)
    return torch.gather(offsets, -2, order).flatten(-2).float()


def displacement(positions: torch.Tensor, next_positions: torch.Tensor, size: int) -> torch.Tensor:
    """Change of each entity's cell measured on the torus: [..., 5, 2] long.

    The regression world model's target: the thesis's "change of the state
    features", taken the short way round so wrapping at an edge is a step of
    one cell rather than of N - 1.
    """
    return signed_offset(positions, next_positions, size)


def displacement_class(positions: torch.Tensor, next_positions: torch.Tensor, size: int) -> torch.Tensor:
    """Index of each entity's move in ``torus.DELTAS`` (4 = stay): [..., 5] long.

    Raises ``ValueError`` if an entity moved by something other than one step
    or none, which no pursuit transition does.
    """
    step = displacement(positions, next_positions, size)
    table = deltas(positions.device)  # [5, 2]
    hits = (step.unsqueeze(-2) == table).all(-1)  # [..., 5 entities, 5 classes]
    if not bool(hits.any(-1).all()):
        bad = step[~hits.any(-1)][0].tolist()
        raise ValueError(f"displacement {bad} is not a pursuit move: allowed are {table.tolist()}")
    return hits.to(torch.uint8).argmax(-1)


def check_state(positions: torch.Tensor, joint_action: torch.Tensor | None = None) -> None:
    """Refuse a batch that is not ``positions[B, 5, 2]`` (and ``joint_action[B, 4]``, when given)."""
    if positions.dim() != 3 or positions.shape[-2:] != (NUM_ENTITIES, 2):
        raise ValueError(f"positions of shape {tuple(positions.shape)} are invalid: expected [B, {NUM_ENTITIES}, 2]")
    if joint_action is not None and joint_action.shape != (*positions.shape[:-2], NUM_PREDATORS):
        raise ValueError(
            f"joint_action of shape {tuple(joint_action.shape)} is invalid: expected "
            f"{[*positions.shape[:-2], NUM_PREDATORS]} (one action per predator)"
        )
