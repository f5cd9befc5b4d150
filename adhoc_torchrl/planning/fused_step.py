"""The learned simulator's step with its integer work compiled (numba): the same
outputs as the models' torch methods, for a fraction of their per-call cost.

A simulated step of the ``mcts`` agent runs three small networks; at the batch
sizes of a search (125 states for one root) the dozens of tiny torch ops around
them (features, one-hot inputs, rounding, wrapping, conflict repair, capture
features) cost more than the networks. Here every integer part is one compiled
loop over the batch, and everything float stays in torch: the networks, the
softmax and the categorical draws (``sampling``'s, the same ``torch.rand`` calls
in the same order), so the outputs are those of ``TeammateModel.sample_actions``
and ``sample_next`` bit for bit (``tests/test_fused_step.py`` holds them to it).

``FusedTeammates`` and ``FusedDynamics`` are the two parts of a
``simulators.PursuitSimulator``; on tensors off the CPU they call the models'
own torch methods. Kernels compile at their first call and are cached on disk
(``cache=True``: numba keys the cache by this file and the argument types).
"""
from __future__ import annotations

import signal
import warnings
from contextlib import contextmanager
from typing import Iterator

import numpy as np
import torch

from adhoc_torchrl.envs.rules import NUM_ENTITIES, NUM_PREDATORS
from adhoc_torchrl.envs.torus import DELTAS
from adhoc_torchrl.learning.features import (
    CAPTURE_FEATURES,
    DISPLACEMENTS,
    TEAMMATE_INPUTS,
    WORLD_INPUTS,
    check_state,
)
from adhoc_torchrl.learning.precision import PlannerCopy
from adhoc_torchrl.learning.sampling import sample_categorical, softmax
from adhoc_torchrl.learning.teammate_model import TeammateModel
from adhoc_torchrl.learning.world_models import CategoricalWorldModel, WorldModel

try:
    from numba import njit
except ImportError:  # the torch path serves (``available`` warns once)
    njit = None

_DELTAS = DELTAS.numpy()  # [5, 2] the (dx, dy) of each displacement class
_warned = False


def available() -> bool:
    """Whether the compiled step can run here (numba imports); warns once where not."""
    global _warned
    if njit is None and not _warned:
        warnings.warn("numba is not installed: the learned simulator runs its torch path "
                      "(the same numbers, slower on CPU)", RuntimeWarning, stacklevel=2)
        _warned = True
    return njit is not None


_HELD = (signal.SIGINT, signal.SIGTERM)


@contextmanager
def _interrupts_held() -> Iterator[None]:
    """Ctrl-C and SIGTERM wait until the compiled code returns: numba compiles a kernel at its
    first call and saves it through a ctypes callback, where an interrupt raised would be
    swallowed and the run would go on. Held, it is raised as the call returns. POSIX only."""
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, _HELD)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def _kernel(function):
    return njit(cache=True, nogil=True)(function) if njit is not None else function


@_kernel
def _offset(source, target, size):
    """Shortest signed offset from ``source`` to ``target`` on one axis, in
    ``[-(N-1)//2, N//2]`` (``torus.signed_offset``)."""
    gap = (target - source) % size
    return gap - size if gap > size // 2 else gap


@_kernel
def _reach(x, y, dx, dy, size):
    """The flat cell id (``x * N + y``) that a move by (dx, dy) from (x, y) reaches on the torus."""
    return ((x + dx) % size) * size + (y + dy) % size


@_kernel
def _insert_sorted(keys, offsets, count, key, dx, dy):
    """Insert ``key`` and its offset (dx, dy) into ``keys[:count]``, kept ascending, and
    ``offsets[:count]`` beside it (an insertion sort over a few elements)."""
    j = count
    while j > 0 and keys[j - 1] > key:
        keys[j], offsets[j, 0], offsets[j, 1] = keys[j - 1], offsets[j - 1, 0], offsets[j - 1, 1]
        j -= 1
    keys[j], offsets[j, 0], offsets[j, 1] = key, dx, dy


@_kernel
def _teammate_features(positions, size, targets, out):
    """``features.teammate_features``: positions [B, 5, 2] int64 -> out [B, 3, F] float32,
    F = 8 (``thesis``) or 35 (``targets``).

    Row v (predator v + 1): its offset to the prey, then its offsets to the other
    three predators ordered by toroidal distance, ties by lower index; with ``targets``,
    then each predator's distance to each cell around the prey, how many others are
    nearer to each cell and as near, and which others have a lower index."""
    keys = np.empty(3, np.int64)
    offsets = np.empty((4, 2), np.int64)  # row 0 the viewer's own (0, 0), then the others sorted
    distance = np.empty((4, 4), np.int64)  # [predator, cell]
    offsets[0, 0], offsets[0, 1] = 0, 0
    for b in range(positions.shape[0]):
        for v in range(3):
            seer = v + 2  # entity of predator v + 1
            x, y = positions[b, seer, 0], positions[b, seer, 1]
            px = _offset(x, positions[b, 0, 0], size)
            py = _offset(y, positions[b, 0, 1], size)
            out[b, v, 0], out[b, v, 1] = px, py
            k = 0
            for other in range(4):
                if other == v + 1:
                    continue
                dx = _offset(x, positions[b, other + 1, 0], size)
                dy = _offset(y, positions[b, other + 1, 1], size)
                _insert_sorted(keys, offsets[1:], k, (abs(dx) + abs(dy)) * 4 + other, dx, dy)
                k += 1
            for j in range(3):
                out[b, v, 2 + 2 * j] = offsets[j + 1, 0]
                out[b, v, 3 + 2 * j] = offsets[j + 1, 1]
            if not targets:
                continue
            for p in range(4):
                for c in range(4):
                    cx = (px - offsets[p, 0] + _DELTAS[c, 0]) % size
                    cy = (py - offsets[p, 1] + _DELTAS[c, 1]) % size
                    distance[p, c] = min(cx, size - cx) + min(cy, size - cy)
                    out[b, v, 8 + 4 * p + c] = distance[p, c]
            for c in range(4):
                nearer, as_near = 0, 0
                for p in range(1, 4):
                    nearer += distance[p, c] < distance[0, c]
                    as_near += distance[p, c] == distance[0, c]
                out[b, v, 24 + c], out[b, v, 28 + c] = nearer, as_near
            for j in range(3):
                out[b, v, 32 + j] = keys[j] % 4 < v + 1


@_kernel
def _world_inputs(positions, joint, size, relative, out):
    """The world models' input row: positions [B, 5, 2], joint [B, 4] -> out [B, 26]
    float32 (the 10 coordinates, then the one-hot joint action), or with ``relative``
    [B, 24] (each predator's signed offset from the prey, then the joint action)."""
    state = 8 if relative else 10
    for b in range(positions.shape[0]):
        if relative:
            for p in range(4):
                out[b, 2 * p] = _offset(positions[b, 0, 0], positions[b, p + 1, 0], size)
                out[b, 2 * p + 1] = _offset(positions[b, 0, 1], positions[b, p + 1, 1], size)
        else:
            for e in range(5):
                out[b, 2 * e] = positions[b, e, 0]
                out[b, 2 * e + 1] = positions[b, e, 1]
        for i in range(state, state + 16):
            out[b, i] = 0.0
        for p in range(4):
            action = joint[b, p]
            if action < 0 or action >= 4:
                raise ValueError("a joint action is out of range: allowed are 0..3")
            out[b, state + 4 * p + action] = 1.0


@_kernel
def _egocentric_inputs(positions, joint, size, out):
    """``features.egocentric_world_inputs``: positions [B, 5, 2], joint [B, 4] -> out
    [B, 5, 24] float32. Row 0 (the prey): its offsets to predators 0..3, then zeros;
    row 1 + p (predator p): its move, its offset to the prey, its offsets
    to the other three in index order, then their moves."""
    for b in range(positions.shape[0]):
        for p in range(4):
            if joint[b, p] < 0 or joint[b, p] >= 4:
                raise ValueError("a joint action is out of range: allowed are 0..3")
        out[b] = 0.0
        px, py = positions[b, 0, 0], positions[b, 0, 1]
        for p in range(4):
            x, y = positions[b, p + 1, 0], positions[b, p + 1, 1]
            out[b, 0, 2 * p] = _offset(px, x, size)
            out[b, 0, 2 * p + 1] = _offset(py, y, size)
            row = p + 1
            out[b, row, joint[b, p]] = 1.0
            out[b, row, 4] = _offset(x, px, size)
            out[b, row, 5] = _offset(y, py, size)
            k = 0
            for q in range(4):
                if q == p:
                    continue
                out[b, row, 6 + 2 * k] = _offset(x, positions[b, q + 1, 0], size)
                out[b, row, 7 + 2 * k] = _offset(y, positions[b, q + 1, 1], size)
                out[b, row, 12 + 4 * k + joint[b, q]] = 1.0
                k += 1


@_kernel
def _settle_row(cells, proposed):
    """``conflicts.resolve_conflicts`` on one world (in place on ``proposed`` [5]):
    entities that would share a cell go back to theirs, until none do."""
    clash = np.empty(5, np.bool_)
    for _ in range(5):
        any_clash = False
        for i in range(5):
            clash[i] = False
            for j in range(5):
                if j != i and proposed[j] == proposed[i]:
                    clash[i] = True
            any_clash |= clash[i]
        if not any_clash:
            return
        for i in range(5):
            if clash[i]:
                proposed[i] = cells[i]


@_kernel
def _clashes(proposed):
    """Whether two entities of one world share a cell: ``conflicts.any_clash``."""
    for i in range(5):
        for j in range(i + 1, 5):
            if proposed[i] == proposed[j]:
                return True
    return False


@_kernel
def _write_state(b, proposed, size, next_positions, capture):
    """World ``b``'s flat cell ids [5] -> next_positions[b] [5, 2], and its capture
    features (``features.capture_features``: the predators' offsets from the prey,
    sorted by x, then y) -> capture[b] [8]."""
    for e in range(5):
        next_positions[b, e, 0] = proposed[e] // size
        next_positions[b, e, 1] = proposed[e] % size
    keys = np.empty(4, np.int64)
    offsets = np.empty((4, 2), np.int64)
    for p in range(4):
        dx = _offset(next_positions[b, 0, 0], next_positions[b, p + 1, 0], size)
        dy = _offset(next_positions[b, 0, 1], next_positions[b, p + 1, 1], size)
        _insert_sorted(keys, offsets, p, dx * (2 * size + 1) + dy, dx, dy)
    for j in range(4):
        capture[b, 2 * j] = offsets[j, 0]
        capture[b, 2 * j + 1] = offsets[j, 1]


@_kernel
def _settle_regression(positions, delta, size, next_positions, capture):
    """``WorldModel.most_likely_next`` from its network's output: positions [B, 5, 2]
    int64, delta [B, 5, 2] float32 -> next_positions [B, 5, 2] int64, capture [B, 8]
    float32. Each displacement rounded (half to even, as ``torch.round``); one that is
    no pursuit move stays put; the sum wraps onto the torus; clashes are repaired."""
    cells = np.empty(5, np.int64)
    proposed = np.empty(5, np.int64)
    for b in range(positions.shape[0]):
        for e in range(5):
            x, y = positions[b, e, 0], positions[b, e, 1]
            dx, dy = np.int64(np.rint(delta[b, e, 0])), np.int64(np.rint(delta[b, e, 1]))
            if abs(dx) + abs(dy) > 1:
                dx, dy = 0, 0
            cells[e] = x * size + y
            proposed[e] = _reach(x, y, dx, dy, size)
        _settle_row(cells, proposed)
        _write_state(b, proposed, size, next_positions, capture)


@_kernel
def _propose(positions, moves, deltas, size, cells, proposed):
    """Each entity's cell and the cell its sampled move reaches: positions [B, 5, 2],
    moves [B, 5] (rows of ``deltas``) -> cells, proposed [B, 5] flat ids; returns the
    worlds where two entities would share a cell ([K] ascending)."""
    bad = np.empty(positions.shape[0], np.int64)
    count = 0
    for b in range(positions.shape[0]):
        for e in range(5):
            x, y = positions[b, e, 0], positions[b, e, 1]
            move = moves[b, e]
            cells[b, e] = x * size + y
            proposed[b, e] = _reach(x, y, deltas[move, 0], deltas[move, 1], size)
        if _clashes(proposed[b]):
            bad[count] = b
            count += 1
    return bad[:count]


@_kernel
def _settle_sampled(cells, proposed, bad, redraws, deltas, size, next_positions, capture):
    """The rest of ``CategoricalWorldModel._sample_proposal``: each clashing world ``bad``
    [K] takes its first valid redraw of ``redraws`` [R, K, 5] (moves), the last one
    repaired where none is valid (the proposal itself where R = 0); then every world
    -> next_positions [B, 5, 2], capture [B, 8] (as ``_settle_regression``)."""
    draws = redraws.shape[0]
    for k in range(bad.shape[0]):
        b = bad[k]
        valid = False
        for r in range(draws):
            for e in range(5):
                x, y = cells[b, e] // size, cells[b, e] % size
                move = redraws[r, k, e]
                proposed[b, e] = _reach(x, y, deltas[move, 0], deltas[move, 1], size)
            if not _clashes(proposed[b]):
                valid = True
                break
        if not valid:
            _settle_row(cells[b], proposed[b])
    for b in range(cells.shape[0]):
        _write_state(b, proposed[b], size, next_positions, capture)


def _model(model):
    """The module that computes: a ``PlannerCopy``'s current copy, else ``model`` itself."""
    return model.current() if isinstance(model, PlannerCopy) else model


class FusedTeammates:
    """``TeammateModel.sample_actions`` (of ``model``, or of its ``PlannerCopy``) with
    the teammates' views computed by one compiled loop: [B, 5, 2] -> [B, 3] long."""

    def __init__(self, model: TeammateModel | PlannerCopy):
        self.model = model

    @torch.no_grad()
    def __call__(self, positions: torch.Tensor, generator: torch.Generator | None) -> torch.Tensor:
        if positions.device.type != "cpu":
            return self.model.sample_actions(positions, generator)
        check_state(positions)
        model = _model(self.model)
        features = torch.empty((positions.shape[0], NUM_PREDATORS - 1, TEAMMATE_INPUTS[model.inputs]))
        with _interrupts_held():
            _teammate_features(positions.contiguous().numpy(), model.size, model.inputs == "targets", features.numpy())
        return sample_categorical(softmax(model.net(features)), generator)


class FusedDynamics:
    """``sample_next`` of a world model (``WorldModel`` or ``CategoricalWorldModel``, or
    a ``PlannerCopy`` of one) with its integer work compiled: [B, 5, 2], [B, 4] ->
    (next positions [B, 5, 2] long, captured [B] bool)."""

    def __init__(self, model: WorldModel | CategoricalWorldModel | PlannerCopy):
        self.model = model

    @torch.no_grad()
    def __call__(
        self, positions: torch.Tensor, joint_action: torch.Tensor, generator: torch.Generator | None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        if positions.device.type != "cpu":
            return self.model.sample_next(positions, joint_action, generator)
        check_state(positions, joint_action)
        model = _model(self.model)
        batch, size = positions.shape[0], model.size
        positions = positions.contiguous().numpy()
        joint = joint_action.contiguous().numpy()
        if model.inputs == "egocentric":
            inputs = torch.empty((batch, NUM_ENTITIES, WORLD_INPUTS["egocentric"]))
            with _interrupts_held():
                _egocentric_inputs(positions, joint, size, inputs.numpy())
        else:
            inputs = torch.empty((batch, WORLD_INPUTS[model.inputs]))
            with _interrupts_held():
                _world_inputs(positions, joint, size, model.inputs == "relative", inputs.numpy())
        output = model.net(inputs).reshape(batch, -1)  # [B, 10] or [B, 25]
        next_positions = torch.empty((batch, NUM_ENTITIES, 2), dtype=torch.long)
        capture = torch.empty((batch, CAPTURE_FEATURES))
        if isinstance(model, CategoricalWorldModel):
            probs = softmax(output.unflatten(-1, (NUM_ENTITIES, DISPLACEMENTS)))  # [B, 5, 5]
            cells, proposed = np.empty((batch, NUM_ENTITIES), np.int64), np.empty((batch, NUM_ENTITIES), np.int64)
            moves = sample_categorical(probs, generator).numpy()
            with _interrupts_held():
                bad = _propose(positions, moves, _DELTAS, size, cells, proposed)
            if bad.shape[0] and model.max_redraws:
                redraws = sample_categorical(probs[torch.from_numpy(bad)], generator, model.max_redraws)  # [R, K, 5]
            else:
                redraws = torch.empty((0, bad.shape[0], NUM_ENTITIES), dtype=torch.long)
            with _interrupts_held():
                _settle_sampled(cells, proposed, bad, redraws.numpy(), _DELTAS, size, next_positions.numpy(),
                                capture.numpy())
        else:
            with _interrupts_held():
                _settle_regression(positions, output.reshape(batch, NUM_ENTITIES, 2).numpy(), size,
                                   next_positions.numpy(), capture.numpy())
        return next_positions, model.capture_head.net(capture).squeeze(-1) > 0


def fused_teammates(model):
    """The compiled teammate sampler for a ``TeammateModel`` (or its ``PlannerCopy``)
    where numba runs; any other sampler (a library, a stub) as its own ``sample_actions``."""
    if isinstance(_model(model), TeammateModel) and available():
        return FusedTeammates(model)
    return model.sample_actions


def fused_dynamics(model):
    """The compiled dynamics for a pursuit world model (or its ``PlannerCopy``) where
    numba runs; any other model as its own ``sample_next``."""
    if isinstance(_model(model), (WorldModel, CategoricalWorldModel)) and available():
        return FusedDynamics(model)
    return model.sample_next
