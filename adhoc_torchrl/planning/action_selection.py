"""Action selection rules: inside the tree (``SelectionRule``), at the root
(``RootSelection``, optional) and for the action played (``RootChoice``).

A new rule (PUCT, progressive widening, a most-visited root choice) is one
function of the same signature, handed to ``uct_search``.
"""
from __future__ import annotations

import math
from functools import lru_cache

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


@lru_cache(maxsize=64)
def halving_schedule(actions: int, playouts: int) -> tuple[int, ...]:
    """Sequential halving's plan for one root (Karnin, Koren and Somekh 2013, as the
    root of Gumbel MuZero, Danihelka et al. 2022, schedules it): entry ``p`` is the
    visit count the root action of playout ``p`` must already have.

    The playouts run in ceil(log2 A) phases of about equal budget; a phase gives each
    action still in the race the same number of visits, one round after another
    (a round is one visit to each, so within a round the entries repeat the same
    count), and then the better half stays, never fewer than two. Playouts left
    after the last phase go on in rounds over the last two.
    """
    phases = max(1, math.ceil(math.log2(actions))) if actions > 1 else 1
    counts, plan, racing = 0, [], actions
    while len(plan) < playouts:
        rounds = max(1, playouts // (phases * racing))
        for _ in range(rounds):
            plan.extend([counts] * racing)
            counts += 1
        racing = max(min(2, actions), racing // 2)
    return tuple(plan[:playouts])


def sequential_halving(visits: torch.Tensor, value_sums: torch.Tensor, budget: torch.Tensor) -> torch.Tensor:
    """The root action of each tree's next playout under ``halving_schedule``: of the
    actions whose visits equal the count the plan asks for, the one with the best mean
    return (ties to the lowest index), so each round visits the actions still racing
    best first, and the ones a phase drops are never visited again.

    [M, A] visit counts and return sums, [M] long each tree's playout budget -> [M] long.
    """
    done = visits.sum(-1).long()  # [M] playouts this tree has had
    wanted = torch.empty_like(done)
    for total in budget.unique().tolist():
        rows = budget == total
        plan = torch.tensor(halving_schedule(visits.shape[-1], int(total)), device=budget.device)
        wanted[rows] = plan[done[rows]]
    means = value_sums / visits.clamp(min=1)
    return means.masked_fill(visits != wanted.unsqueeze(-1).to(visits.dtype), float("-inf")).argmax(-1)


def best_of_most_visited(visits: torch.Tensor, values: torch.Tensor) -> torch.Tensor:
    """Sequential halving's choice: of the most visited root actions (the last ones in the
    race), the one with the best mean return, ties to the lowest index: [B, A] -> [B] long."""
    most = visits.max(-1, keepdim=True).values
    return values.masked_fill((visits < most) | (visits == 0), float("-inf")).argmax(-1)
