"""Small hand-made MDPs with known action values, as ``Simulator``s.

A state is a [1] long tensor, an index into tabular transition and reward
tables. Every episode of these MDPs ends within a few steps, so value
iteration gives the exact optimal action values.
"""
from __future__ import annotations

import itertools

import torch

BACK, FORWARD = 0, 1
SAFE, GAMBLE = 0, 1


class TabularMDP:
    """s' ~ P[s, a]; reward R[s, a, s']; terminated where ``terminal[s']``."""

    def __init__(self, num_states: int, num_actions: int, edges, terminal):
        """``edges``: (s, a, s', probability, reward) tuples; states without edges for
        an action stay put. ``terminal``: the terminal state indices."""
        self.P = torch.zeros(num_states, num_actions, num_states)
        self.R = torch.zeros(num_states, num_actions, num_states)
        for s, a, nxt, p, r in edges:
            self.P[s, a, nxt] += p
            self.R[s, a, nxt] = r
        for s, a in itertools.product(range(num_states), range(num_actions)):
            if self.P[s, a].sum() == 0:
                self.P[s, a, s] = 1.0
        self.terminal = torch.zeros(num_states, dtype=torch.bool)
        self.terminal[list(terminal)] = True
        self.num_actions = num_actions

    def step(self, states, actions, generator):
        s = states[:, 0]
        nxt = torch.multinomial(self.P[s, actions], 1, generator=generator)  # [B, 1]
        return nxt, self.R[s, actions, nxt[:, 0]], self.terminal[nxt[:, 0]]

    def q_values(self, state: int = 0, horizon: int = 100) -> torch.Tensor:
        """Optimal undiscounted action values of ``state`` ([A]) over at most ``horizon``
        steps (the default outlasts every episode): ``horizon`` sweeps of value iteration."""
        P, R = self.P.double(), self.R.double()
        v = torch.zeros(P.shape[0], dtype=torch.float64)
        for _ in range(horizon):
            q = (P * (R + torch.where(self.terminal, 0.0, v))).sum(-1)  # [S, A]
            v = q.max(-1).values
        return q[state]


def race(length: int = 3, deadline: int = 5, slip: float = 0.0) -> TabularMDP:
    """Reach cell ``length`` from cell 0 (state 0) within ``deadline`` steps.

    State (cell, time). FORWARD moves one cell on (with probability ``1 - slip``,
    else it stays), BACK one cell back (never below 0). Reward -1 per step, 0
    for the step that reaches the goal; the goal and the deadline are terminal.
    Deterministic for ``slip = 0``.
    """
    times = deadline + 1
    index = lambda cell, t: cell * times + t  # noqa: E731
    edges, terminal = [], []
    for cell, t in itertools.product(range(length + 1), range(times)):
        if cell == length or t == deadline:
            terminal.append(index(cell, t))
            continue
        reward = 0.0 if cell + 1 == length else -1.0
        edges.append((index(cell, t), FORWARD, index(cell + 1, t + 1), 1.0 - slip, reward))
        edges.append((index(cell, t), FORWARD, index(cell, t + 1), slip, -1.0))
        edges.append((index(cell, t), BACK, index(max(cell - 1, 0), t + 1), 1.0, -1.0))
    return TabularMDP((length + 1) * times, 2, edges, terminal)


def gamble() -> TabularMDP:
    """One real choice at the root (state 0), then chance alone.

    SAFE: a step to state 1 (reward -1); from there the goal follows at once or
    after one more step, by a coin flip. GAMBLE: the goal at once with
    probability 0.4, else a three-step detour. Every later action is
    irrelevant, so each root action's value is a plain expectation:
    Q = [-1.5, -1.8].
    """
    goal = 6
    edges = [(0, SAFE, 1, 1.0, -1.0), (0, GAMBLE, goal, 0.4, 0.0), (0, GAMBLE, 3, 0.6, -1.0)]
    for a in (SAFE, GAMBLE):
        edges += [(1, a, goal, 0.5, 0.0), (1, a, 2, 0.5, -1.0), (2, a, goal, 1.0, 0.0)]
        edges += [(3, a, 4, 1.0, -1.0), (4, a, 5, 1.0, -1.0), (5, a, goal, 1.0, 0.0)]
    return TabularMDP(7, 2, edges, [goal])


def bandit(means: list[float], spread: float = 1.0) -> TabularMDP:
    """One step: action ``a`` ends the episode with reward ``means[a] + spread`` or
    ``means[a] - spread``, by a coin flip, so Q = ``means`` and every return is noisy."""
    edges = []
    for a, mean in enumerate(means):
        edges += [(0, a, 1 + 2 * a, 0.5, mean + spread), (0, a, 2 + 2 * a, 0.5, mean - spread)]
    return TabularMDP(1 + 2 * len(means), len(means), edges, range(1, 1 + 2 * len(means)))
