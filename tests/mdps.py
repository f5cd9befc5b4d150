"""Small hand-made MDPs with known action values, as ``Simulator``s.

A state is a [1] long tensor: an index into tabular transition and reward
tables. Both MDPs below are races along a short line with a deadline, so every
episode ends within ``deadline`` steps and the optimal action values follow by
backward induction.
"""
from __future__ import annotations

import itertools

import torch

BACK, FORWARD = 0, 1


class TabularMDP:
    """s' ~ P[s, a]; reward R[s, a, s']; terminated where ``terminal[s']``."""

    def __init__(self, P: torch.Tensor, R: torch.Tensor, terminal: torch.Tensor):
        self.P, self.R, self.terminal = P, R, terminal
        self.num_actions = P.shape[1]

    def step(self, states, actions, generator):
        s = states[:, 0]
        nxt = torch.multinomial(self.P[s, actions], 1, generator=generator)  # [B, 1]
        return nxt, self.R[s, actions, nxt[:, 0]], self.terminal[nxt[:, 0]]

    def q_values(self, state: int, sweeps: int = 100) -> torch.Tensor:
        """Optimal undiscounted action values of ``state`` ([A]) by value iteration."""
        v = torch.zeros(self.P.shape[0], dtype=torch.float64)
        P, R = self.P.double(), self.R.double()
        for _ in range(sweeps):
            q = (P * (R + torch.where(self.terminal, 0.0, v))).sum(-1)  # [S, A]
            v = q.max(-1).values
        return q[state]


def race(length: int = 3, deadline: int = 4, slip: float = 0.0) -> TabularMDP:
    """Reach cell ``length`` from cell 0 within ``deadline`` steps.

    State (cell, time). FORWARD moves one cell on (with probability ``1 - slip``;
    else it stays), BACK one cell back (never below 0). Reward -1 per step, 0 for
    the step that reaches the goal; the goal and the deadline are terminal.
    The start state is index 0.
    """
    cells, times = length + 1, deadline + 1
    index = lambda cell, t: cell * times + t  # noqa: E731
    n = cells * times
    P = torch.zeros(n, 2, n)
    R = torch.full((n, 2, n), -1.0)
    terminal = torch.zeros(n, dtype=torch.bool)
    for cell, t in itertools.product(range(cells), range(times)):
        s = index(cell, t)
        if cell == length or t == deadline:
            terminal[s] = True
            P[s, :, s] = 1.0  # never stepped from; keeps the table stochastic
            continue
        up = index(cell + 1, t + 1)
        P[s, FORWARD, up] += 1.0 - slip
        P[s, FORWARD, index(cell, t + 1)] += slip
        P[s, BACK, index(max(cell - 1, 0), t + 1)] = 1.0
        if cell + 1 == length:
            R[s, FORWARD, up] = 0.0
    return TabularMDP(P, R, terminal)
