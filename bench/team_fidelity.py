"""Do our hand-coded teams behave as the thesis code's do?

For each team and size: the all-hand-coded team's mean steps to capture over
``--episodes`` evaluation episodes with a 90% t-interval, through the training
script's own config and evaluation (what ``python train.py agent=handcoded
team=<team> world=<N> eval.episodes=3000`` prints), and how often the batched
team's action equals the thesis code's rule as the tests' pure-Python reference
writes it (``adhoc_torchrl/testing/reference.py``: the exact A* for ``aware``), on random
states and on states the team itself visits. Decisions where the rule moves at
random are not counted. ``--override`` measures a variant, e.g.
``--override team.path=shortest``; its agreement is still with the thesis rule.

    PYTHONPATH=. python bench/team_fidelity.py [--sizes 5 10 20] [--episodes 3000] [--override team.path=shortest]
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import torch

from adhoc_torchrl.envs.registry import make_team
from adhoc_torchrl.envs.rules import captured, sample_start_positions, transition
from adhoc_torchrl.experiment.config import compose_config
from adhoc_torchrl.experiment.protocol import Experiment
from adhoc_torchrl.experiment.schedule import team_options
from adhoc_torchrl.machine import machine_line
from adhoc_torchrl.testing import reference as ref


def visited_states(team, size: int, starts: int, steps: int, generator: torch.Generator) -> torch.Tensor:
    """The states ``team`` passes through from ``starts`` random starts, captures dropped: [M, 5, 2]."""
    positions = sample_start_positions(starts, size, generator)
    seen = []
    for _ in range(steps):
        positions, done = transition(positions, team(positions, size, generator), size, generator)
        seen.append(positions[~done])
    return torch.cat(seen)


def agreement(name: str, team, states: torch.Tensor, size: int, generator: torch.Generator) -> tuple[float, int]:
    """Share of deterministic decisions where the batched team acts as the thesis rule, and their count."""
    actions = team(states, size, generator).tolist()
    agree = total = 0
    for row, got in zip(states.tolist(), actions):
        world = [tuple(p) for p in row]
        dest = ref.aware_destinations(world, size) if name == "aware" else None
        for i in range(4):
            expected = ref.greedy_action(world, i, size, None) if name == "greedy" else ref.aware_action(world, i, size, None, dest)
            if expected is not None:
                total += 1
                agree += got[i] == expected
    return agree / max(total, 1), total


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--teams", nargs="+", default=["greedy", "aware"])
    parser.add_argument("--sizes", type=int, nargs="+", default=[5, 10, 20])
    parser.add_argument("--episodes", type=int, default=3000)
    parser.add_argument("--states", type=int, default=2000, help="states per kind for the agreement")
    parser.add_argument("--override", nargs="*", default=[], help="config overrides, e.g. team.path=shortest")
    args = parser.parse_args()
    print(machine_line(), flush=True)
    print(f"{'team':7s} {'N':>3s} | {'mean steps [90% CI]':>24s} capped | agree random  agree on-policy | overrides")
    for name in args.teams:
        for size in args.sizes:
            cfg = compose_config(
                "agent=handcoded", f"team={name}", f"world.size={size}", f"eval.episodes={args.episodes}",
                "logger.tensorboard=false", *args.override,
            )
            with tempfile.TemporaryDirectory() as run_dir:
                score = Experiment(cfg, Path(run_dir), progress=False).evaluate(0)
            team = make_team(name, **team_options(cfg))
            generator = torch.Generator().manual_seed(size)
            random_states = sample_start_positions(args.states, size, generator)
            random_states = random_states[~captured(random_states, size)]
            on_policy = visited_states(team, size, args.states // 20, 20, generator)[: args.states]
            random_agree, _ = agreement(name, team, random_states, size, generator)
            policy_agree, _ = agreement(name, team, on_policy, size, generator)
            interval = f"{score['mean']:.2f} [{score['low']:.2f}, {score['high']:.2f}]"
            print(f"{name:7s} {size:3d} | {interval:>24s} {score['capped']:6d} | {100 * random_agree:11.2f}% "
                  f"{100 * policy_agree:14.2f}% | {' '.join(args.override) or '-'}", flush=True)


if __name__ == "__main__":
    main()
