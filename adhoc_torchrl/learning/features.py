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

TEAMMATE_FEATURES = 8
STATE_FEATURES = 2 * NUM_ENTITIES
JOINT_ACTION_FEATURES = NUM_PREDATORS * NUM_MOVES
CAPTURE_FEATURES = 2 * NUM_PREDATORS
DISPLACEMENTS = NUM_MOVES + 1  # up, down, left, right, stay: the rows of torus.DELTAS


def predator_features(positions: torch.Tensor, size: int, viewers: slice = slice(None)) -> torch.Tensor:
    """Each predator's view of the state (thesis §5.3.1): [..., 5, 2] -> [..., 4, 8]
    (or only the rows of ``viewers``, a slice of predators 0..3: -> [..., V, 8]).

    Row p holds the signed toroidal offset from predator p to the prey, then to
    the other three predators nearest first (ties: lower index). Nothing in it
    names a predator, so relabelling teammates permutes rows and nothing else,
    which is what lets one network serve every (homogeneous) teammate.
    """
    predators = positions[..., PREY + 1 :, :]  # [..., 4, 2]
    seen = predators[..., viewers, :]  # [..., V, 2]
    to_prey = signed_offset(seen, positions[..., PREY : PREY + 1, :], size)  # [..., V, 2]
    to_others = signed_offset(seen.unsqueeze(-2), predators.unsqueeze(-3), size)  # [..., V from, 4 to, 2]
    distance = to_others.abs().sum(-1)  # [..., V, 4]; |signed offset| is the axis distance
    own = torch.eye(NUM_PREDATORS, dtype=torch.bool, device=positions.device)[viewers]  # [V, 4]
    distance = distance.masked_fill(own, 4 * size)  # oneself sorts last and is cut off
    order = distance.sort(dim=-1, stable=True).indices[..., : NUM_PREDATORS - 1]  # [..., V, 3]
    nearest = torch.gather(to_others, -2, order.unsqueeze(-1).expand(*order.shape, 2))  # [..., V, 3, 2]
    return torch.cat((to_prey, nearest.flatten(-2)), dim=-1).float()


def teammate_features(positions: torch.Tensor, size: int) -> torch.Tensor:
    """The views of teammates 1..3 (predators 1..3): [..., 5, 2] -> [..., 3, 8]."""
    return predator_features(positions, size, slice(1, None))


def own_features(positions: torch.Tensor, size: int) -> torch.Tensor:
    """Predator 0's view: [..., 5, 2] -> [..., 8]."""
    return predator_features(positions, size, slice(0, 1)).squeeze(-2)


def state_features(positions: torch.Tensor) -> torch.Tensor:
    """The world model's 10 state numbers (thesis §5.3.2): (x, y) of prey, then predators 0..3."""
    return positions.flatten(-2).float()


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
