"""Plain single-world pure-Python pursuit rules and teams: the oracle for the tests
and the baseline of ``bench/env_throughput.py``. Written from docs/world.md directly,
sharing no code with the rest of the package.

A state is a list of five (x, y) tuples: prey, then predators 0..3.
Actions: 0 up (y+1), 1 down (y-1), 2 left (x-1), 3 right (x+1), 4 stay.
"""
from __future__ import annotations

import heapq
import math
import random
from collections import deque

MOVES = [(0, 1), (0, -1), (-1, 0), (1, 0), (0, 0)]


def move(cell, action, n):
    dx, dy = MOVES[action]
    return ((cell[0] + dx) % n, (cell[1] + dy) % n)


def dist(a, b, n):
    ax, ay = abs(a[0] - b[0]) % n, abs(a[1] - b[1]) % n
    return min(ax, n - ax) + min(ay, n - ay)


# The prey's neighbour cells are scanned right, left, up, down (docs/world.md).
SCAN = (3, 2, 0, 1)


def prey_cells(state, n, order=SCAN):
    return [move(state[0], a, n) for a in order]


def is_capture(state, n):
    predators = set(state[1:])
    return all(c in predators for c in prey_cells(state, n))


def apply_moves(state, moves, order, n):
    """moves: one action per entity (prey first); order: the turn order."""
    state = list(state)
    for e in order:
        target = move(state[e], moves[e], n)
        if target not in state:
            state[e] = target
    return state


def step(state, predator_actions, n, rng: random.Random, prey_can_stay=True):
    prey_action = rng.randrange(5 if prey_can_stay else 4)
    order = list(range(5))
    rng.shuffle(order)
    nxt = apply_moves(state, [prey_action, *predator_actions], order, n)
    return nxt, is_capture(nxt, n)


def start_state(n, rng: random.Random):
    cells = rng.sample(range(n * n), 5)
    return [(c // n, c % n) for c in cells]


def toward_adjacent(src, dst, n):
    for a in range(4):
        if move(src, a, n) == dst:
            return a
    return None


def axis_step(s, t, n, positive, negative):
    fwd = (t - s) % n
    if fwd == 0 or 2 * fwd == n:
        return None
    return positive if 2 * fwd < n else negative


def greedy_action(state, i, n, rng, cell_order=SCAN):
    """Action of predator i (0..3); None where the rule falls back to random."""
    me, prey = state[1 + i], state[0]
    if dist(me, prey, n) == 1:
        return toward_adjacent(me, prey, n)
    free = [c for c in prey_cells(state, n, cell_order) if c not in state]
    if not free:
        return None
    target = min(free, key=lambda c: dist(me, c, n))  # min keeps the first of ties
    fx, fy = (target[0] - me[0]) % n, (target[1] - me[1]) % n
    dx, dy = min(fx, n - fx), min(fy, n - fy)
    xa = axis_step(me[0], target[0], n, 3, 2)
    ya = axis_step(me[1], target[1], n, 0, 1)
    x_ok = xa is not None and move(me, xa, n) not in state
    y_ok = ya is not None and move(me, ya, n) not in state
    if x_ok and (dx > dy or not y_ok):
        return xa
    if y_ok and (dx <= dy or not x_ok):
        return ya
    return None


def aware_destinations(state, n, cell_order=SCAN):
    cells = prey_cells(state, n, cell_order)
    left_pred, left_cells = [0, 1, 2, 3], [0, 1, 2, 3]
    dest = {}
    while left_pred:
        best = None
        for p in left_pred:
            c = min(left_cells, key=lambda k: dist(state[1 + p], cells[k], n))
            d = dist(state[1 + p], cells[c], n)
            if best is None or d > best[0]:
                best = (d, p, c)
        _, p, c = best
        dest[p] = cells[c]
        left_pred.remove(p)
        left_cells.remove(c)
    return dest


def bfs_from(goal, blocked, n):
    """Distances to ``goal`` over free cells (BFS on the torus)."""
    far = {goal: 0}
    queue = deque([goal])
    while queue:
        c = queue.popleft()
        for a in range(4):
            nb = move(c, a, n)
            if nb not in far and nb not in blocked:
                far[nb] = far[c] + 1
                queue.append(nb)
    return far


def shortest_steps(me, dest, blocked, n):
    """The moves that start a shortest path from ``me`` to ``dest`` around ``blocked``."""
    far = bfs_from(dest, blocked, n)
    if me not in far:
        return []
    return [a for a in range(4) if far.get(move(me, a, n)) == far[me] - 1]


class Queued:
    """A cell in the thesis search's heap, ordered by priority and nothing else."""

    def __init__(self, priority, steps, cell, first):
        self.priority, self.steps, self.cell, self.first = priority, steps, cell, first

    def __lt__(self, other):
        return self.priority < other.priority


def thesis_astar(me, dest, blocked, n, tested=None):
    """The thesis code's A* (docs/world.md): the first move or None.

    The start's open neighbours are queued with priority 1 + distance to the
    destination; every later cell with steps + distance from the *start*. Ties
    fall as Python's heapq leaves them (neighbours in SCAN order, the first
    queue heapified). ``tested`` collects every cell checked for an obstacle.
    """
    def open_cell(c):
        if tested is not None:
            tested.add(c)
        return c == dest or (c != me and c not in blocked)

    heap = [Queued(1 + dist(move(me, a, n), dest, n), 1, move(me, a, n), a) for a in SCAN if open_cell(move(me, a, n))]
    heapq.heapify(heap)
    done = {me}
    while heap:
        node = heapq.heappop(heap)
        if node.cell == dest:  # the first time it leaves the heap: it was never expanded
            return node.first
        if node.cell not in done:
            done.add(node.cell)
            steps = node.steps + 1
            for c in (move(node.cell, a, n) for a in SCAN):
                if open_cell(c):
                    heapq.heappush(heap, Queued(steps + dist(me, c, n), steps, c, node.first))
    return None


def thesis_stand_in(me, prey, dest, mates, blocked, n, cell_order=SCAN):
    """The batched rule that stands in for ``thesis_astar`` (adhoc_torchrl/envs/thesis_path.py):
    the search around the prey alone where none of ``mates`` is on a cell it
    tested; else that step if it starts a shortest path, else the first shortest
    step in ``cell_order``."""
    tested = set()
    prefer = thesis_astar(me, dest, {prey}, n, tested)
    if prefer is not None and not any(m in tested for m in mates):
        return prefer
    steps = shortest_steps(me, dest, blocked, n)
    if prefer in steps:
        return prefer
    return next((a for a in cell_order if a in steps), None)


def aware_action(state, i, n, rng, dest=None, cell_order=SCAN, held_destination="approach", path="thesis"):
    """Action of aware predator i; None where the rule falls back to random. ``path``:
    ``thesis`` (the thesis code's A*), ``stand_in`` (the batched team's rule for
    it) or ``shortest`` (ties in action order)."""
    me, prey = state[1 + i], state[0]
    dest = (dest or aware_destinations(state, n, cell_order))[i]
    if me == dest:
        return toward_adjacent(me, prey, n)
    blocked = set(state) - {me}
    if held_destination == "approach":
        blocked.discard(dest)
    elif dest in blocked:
        return None
    if path == "thesis":
        return thesis_astar(me, dest, blocked, n)
    if path == "stand_in":
        mates = [p for j, p in enumerate(state[1:]) if j != i and p in blocked]
        return thesis_stand_in(me, prey, dest, mates, blocked, n, cell_order)
    steps = shortest_steps(me, dest, blocked, n)
    return steps[0] if steps else None


def team_actions(team, state, n, rng):
    """All four predators' actions (default options), random where the rule says so."""
    if team in ("probabilistic", "greedy_probabilistic"):
        rule = probabilistic_probs if team == "probabilistic" else greedy_probabilistic_probs
        return [rng.choices(range(4), weights=rule(state, i, n))[0] for i in range(4)]
    dest = aware_destinations(state, n) if team == "aware" else None
    out = []
    for i in range(4):
        a = greedy_action(state, i, n, rng) if team == "greedy" else aware_action(state, i, n, rng, dest)
        out.append(rng.randrange(4) if a is None else a)
    return out


def direction(src, dst, n):
    """The thesis code's first step from src toward dst: x the shorter way if it
    differs and is not exactly half-way round, else y by the same rule, else None."""
    for axis, positive, negative in ((0, 3, 2), (1, 0, 1)):
        forward, backward = (dst[axis] - src[axis]) % n, (src[axis] - dst[axis]) % n
        if forward < backward:
            return positive
        if backward < forward:
            return negative
    return None


def softmax_negative(values, sharpness=1.0):
    """exp(-sharpness * v) normalised, the largest term shifted to 1 first."""
    top = max(-sharpness * v for v in values)
    weights = [math.exp(-sharpness * v - top) for v in values]
    return [w / sum(weights) for w in weights]


def ring(prey, d, n):
    """The cells at distance d from the prey, walked as the thesis code walks them."""
    px, py = prey
    for i in range(d):
        yield ((px + i) % n, (py - d + i) % n)
    for i in range(d):
        yield ((px + d - i) % n, (py + i) % n)
    for i in range(d):
        yield ((px - i) % n, (py + d - i) % n)
    for i in range(d):
        yield ((px - d + i) % n, (py - i) % n)


def probabilistic_probs(state, i, n, sharpness=1.0):
    """Predator i's move distribution under probabilistic destinations, [p(up),
    p(down), p(left), p(right)] (the rule in envs/probabilistic.py's docstring);
    ``sharpness`` other than 1 is a wrong rule, for the tests' power checks."""
    me, prey, occupied = state[1 + i], state[0], set(state)
    reach = min(n // 2, dist(me, prey, n))
    if reach == 1:
        probs = [0.0] * 4
        probs[direction(me, prey, n)] = 1.0
        return probs
    probs = [0.0] * 4
    distances = list(range(1, reach))
    ring_probs = softmax_negative(distances, sharpness)
    for d, ring_prob in zip(distances, ring_probs):
        dests = [(c, direction(me, c, n)) for c in ring(prey, d, n)]
        dests = [(c, a) for c, a in dests if c not in occupied and a is not None and move(me, a, n) not in occupied]
        if not dests:
            continue
        for (c, a), p in zip(dests, softmax_negative([dist(me, c, n) for c, _ in dests], sharpness)):
            probs[a] += p * ring_prob
    if sum(probs) == 0:
        probs = [float(move(me, a, n) not in occupied) for a in range(4)]
    return [p / sum(probs) for p in probs]


def greedy_probabilistic_probs(state, i, n, factor=2.0, penalty=3):
    """Predator i's move distribution under greedy-probabilistic, [p(up), p(down),
    p(left), p(right)], step by step as the pursuit code PLASTIC was measured with
    computes it; other ``factor`` or ``penalty`` values are wrong rules, for the tests."""
    me, prey = state[1 + i], state[0]
    dest, nearest = None, None
    for a in SCAN:  # right, left, up, down
        cell = move(prey, a, n)
        if cell == me:
            dest = prey
            break
        if cell not in state and (nearest is None or dist(cell, me, n) < nearest):
            dest, nearest = cell, dist(cell, me, n)
    forward = [(dest[k] - me[k]) % n for k in (0, 1)]
    backward = [(me[k] - dest[k]) % n for k in (0, 1)]
    shorter = [min(forward[k], backward[k]) for k in (0, 1)]
    for a, axis, way in ((3, 0, forward), (2, 0, backward), (0, 1, forward), (1, 1, backward)):
        if move(me, a, n) in state[1:]:  # a teammate (never the prey) in that cell
            way[axis] += penalty

    def first(x1, x2, f):  # the probability of x1 under a softmax with factor f
        return math.exp(f * x1) / (math.exp(f * x1) + math.exp(f * x2))

    along_x = first(shorter[0], shorter[1], factor)
    right, up = first(forward[0], backward[0], -factor), first(forward[1], backward[1], -factor)
    return [(1 - along_x) * up, (1 - along_x) * (1 - up), along_x * (1 - right), along_x * right]
