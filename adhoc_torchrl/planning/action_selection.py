"""Action selection rules: inside the tree (``SelectionRule``) and at the root (``RootChoice``).

A new rule (PUCT, progressive widening, a most-visited root choice) is one
function of the same signature, handed to ``uct_search``.
"""
from __future__ import annotations

import torch


def uct_select(visits: torch.Tensor, value_sums: torch.Tensor, c: float) -> torch.Tensor:
    """UCT (thesis §2.4.1): ``argmax_a Q(a) + c * sqrt(ln N / n(a))``, unvisited actions
    first, ties to the lowest index. [M, A] visit counts and return sums -> [M] long."""
    total = visits.sum(-1, keepdim=True)
    n = visits.clamp(min=1)
    score = value_sums / n + c * torch.sqrt(torch.log(total.clamp(min=1)) / n)
    return score.masked_fill(visits == 0, float("inf")).argmax(-1)  # argmax: first maximum


def best_mean(visits: torch.Tensor, values: torch.Tensor) -> torch.Tensor:
    """The visited root action with the best mean return, ties to the lowest index:
    [B, A] -> [B] long (0 where nothing was visited)."""
    return values.masked_fill(visits == 0, float("-inf")).argmax(-1)
