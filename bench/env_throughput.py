"""Env and team throughput against the plain pure-Python reference, same run.

    python bench/env_throughput.py [--seconds 1.0] [--sizes 5 10 20]

"env" steps the TorchRL env (``env.step`` and ``step_mdp`` with random joint
actions); "rules" is ``world.transition`` alone, the batched rules without
TorchRL's step bookkeeping (what the planner's true simulator calls); "greedy",
"aware", "probabilistic" and "greedy_probabilistic" are the all-hand-coded
teams: the team policy for all four predators plus the env step. Rates are world-steps per second; ratios divide by
the reference's rate for the same size and team, measured in this run (the
reference's plain step for "env" and "rules").
"""
from __future__ import annotations

import argparse
import random
import time

import torch

from adhoc_torchrl.envs.pursuit_env import PursuitEnv
from adhoc_torchrl.envs.registry import TEAMS
from adhoc_torchrl.envs.rules import transition
from adhoc_torchrl.machine import machine_line
from adhoc_torchrl.testing import reference as ref


def rate(step, seconds: float, per_call: int) -> float:
    """Calls of ``step`` per second over at least ``seconds``, times ``per_call``."""
    step()  # warm-up
    calls, began = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - began) < seconds or calls < 3:
        step()
        calls += 1
    return calls * per_call / elapsed


def reference_rate(size: int, team: str | None, seconds: float) -> float:
    rng = random.Random(0)
    state = [ref.start_state(size, rng)]

    def step():
        world = state[0]
        actions = ref.team_actions(team, world, size, rng) if team else [rng.randrange(4) for _ in range(4)]
        world, capture = ref.step(world, actions, size, rng)
        state[0] = ref.start_state(size, rng) if capture else world

    return rate(step, seconds, 1)


def batched_rate(size: int, batch: int, kind: str, seconds: float) -> float:
    env = PursuitEnv(size, batch, max_steps=10**9, seed=0)
    policy = TEAMS.get(kind)
    state = [env.reset()]
    actions = torch.Generator().manual_seed(0)

    def step():
        td = state[0]
        if policy:
            joint = policy(td["positions"], size, env.rng)
        else:
            joint = torch.randint(4, (batch, 4), generator=actions)
        if kind == "rules":  # like the env, captured worlds step on (no reset)
            td.set("positions", transition(td["positions"], joint, size, env.rng)[0])
            return
        out = env.step(td.set(("agents", "action"), joint))
        state[0] = env.step_mdp(out)

    # Warm the episode distribution up so the teams see mid-episode states, not only starts.
    for _ in range(20):
        step()
    return rate(step, seconds, batch)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=1.0, help="time per measurement")
    parser.add_argument("--sizes", type=int, nargs="+", default=[5, 10, 20])
    parser.add_argument("--batches", type=int, nargs="+", default=[1, 1024])
    args = parser.parse_args()
    print(machine_line(), flush=True)
    torch.set_num_threads(1)  # small tensors: a second thread costs more in sync than it gives

    kinds = ["env", "rules", *TEAMS]
    print("aware's x ref compares two algorithms as well as batching: the batched team reads the thesis "
          "path search from its table, the reference runs the thesis's A* for every predator")
    header = f"{'N':>3} {'B':>5} | " + " | ".join(f"{k:>6} steps/s  x ref" for k in kinds)
    print(header)
    print("-" * len(header))
    for size in args.sizes:
        base = {k: reference_rate(size, k if k in TEAMS else None, args.seconds) for k in ("env", *TEAMS)}
        base["rules"] = base["env"]
        print(f"{size:>3} {'ref':>5} | " + " | ".join(f"{base[k]:>14,.0f}  {1.0:>5.1f}" for k in kinds))
        for batch in args.batches:
            cells = []
            for k in kinds:
                r = batched_rate(size, batch, k, args.seconds)
                cells.append(f"{r:>14,.0f}  {r / base[k]:>5.1f}")
            print(f"{size:>3} {batch:>5} | " + " | ".join(cells))


if __name__ == "__main__":
    main()
