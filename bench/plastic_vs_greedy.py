"""Does planning with the true models beat the all-greedy team? (issue 4)

Plays the same start states twice with greedy teammates: once with predator 0
planning (``plastic``: UCT over the true rules and team), once with predator 0
greedy too (the all-hand-coded team). Prints mean steps to capture with 90%
t-intervals and how many episodes hit the step cap.

    PYTHONPATH=. python bench/plastic_vs_greedy.py --sizes 10 20 --episodes 100
"""
from __future__ import annotations

import argparse
import time

import torch
from scipy import stats

from adhoc_torchrl import AdHocEnv
from adhoc_torchrl.mcts_policy import MCTSPolicy
from adhoc_torchrl.simulator import plastic_simulator
from adhoc_torchrl.teams import greedy


def play(env: AdHocEnv, choose, max_steps: int) -> torch.Tensor:
    """Steps to capture of every episode of the env's batch (the cap where none).

    Only unfinished episodes are planned for, so the policy searches ever fewer
    states as episodes end; finished ones step on with action 0, unread.
    """
    td = env.reset()
    batch = td.batch_size[0]
    steps = torch.full((batch,), max_steps)
    live = torch.ones(batch, dtype=torch.bool)
    for t in range(max_steps):
        action = torch.zeros(batch, dtype=torch.long)
        action[live] = choose(td[live])
        td["action"] = action
        td = env.step(td)["next"]  # the next state's positions and step counts
        ended = live & td["terminated"].view(-1)
        steps[ended] = t + 1
        live &= ~ended
        if not live.any():
            break
    return steps


def interval(steps: torch.Tensor, level: float = 0.9) -> tuple[float, float]:
    x = steps.double()
    half = stats.t.ppf(0.5 + level / 2, len(x) - 1) * x.std().item() / len(x) ** 0.5
    return x.mean().item(), half


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 20])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--playouts", type=int, default=1000)
    parser.add_argument("--depth", type=int, default=10)
    parser.add_argument("--max-steps", type=int, default=500)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    for size in args.sizes:
        results = {}
        for agent in ("greedy", "plastic"):
            env = AdHocEnv("greedy", size=size, batch_size=args.episodes, seed=args.seed, max_steps=args.max_steps)
            if agent == "plastic":
                policy = MCTSPolicy(plastic_simulator(greedy, size), playouts=args.playouts, depth=args.depth, seed=args.seed)
                choose = lambda td: policy(td)["action"]  # noqa: E731
            else:
                choose = lambda td: greedy(td["positions"], size, env.rng)[:, 0]  # noqa: E731
            start = time.perf_counter()
            steps = play(env, choose, args.max_steps)
            mean, half = interval(steps)
            results[agent] = (mean, half)
            capped = int((steps >= args.max_steps).sum())
            print(
                f"N={size:2d} {agent:8s} steps {mean:6.1f} ± {half:5.1f} (90% t)  "
                f"capped {capped}/{len(steps)}  [{time.perf_counter() - start:.0f} s]",
                flush=True,
            )
        (g, gh), (p, ph) = results["greedy"], results["plastic"]
        print(f"N={size:2d} intervals {'do not overlap' if p + ph < g - gh else 'overlap'}", flush=True)


if __name__ == "__main__":
    main()
