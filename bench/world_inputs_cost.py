"""What each world-model input kind (``learner.world_inputs``) costs a simulated step, and each
teammate input kind (``learner.teammate_inputs``) the teammates' draw.

The learned simulator's step (``planning/simulators.learned_simulator``: the teammate
model, then the world model and its capture head, compiled where numba runs, as the
planner calls it) on ``--batch`` crowded states of greedy play, for each input kind and
world model kind, the kinds timed in turn within each of ``--rounds`` rounds so that a
noisy machine slows them alike. Untrained models: the cost does not depend on the weights.
Prints the median milliseconds per step of each kind and its ratio to ``absolute`` (the
thesis's); then, the same way, the milliseconds of the teammates' draw (``simulator.teammates``)
of each teammate input kind and its ratio to ``thesis``.

    PYTHONPATH=. python bench/world_inputs_cost.py [--sizes 10 20] [--batch 125] [--threads 1]
"""
from __future__ import annotations

import argparse
import statistics
import time

import torch

from adhoc_torchrl.envs.teams import greedy
from adhoc_torchrl.learning.config import TEAMMATE_INPUT_KINDS, WORLD_INPUT_KINDS, WORLD_MODEL_KINDS
from adhoc_torchrl.learning.teammate_model import TeammateModel
from adhoc_torchrl.learning.world_models import make_world_model
from adhoc_torchrl.machine import machine_line
from adhoc_torchrl.planning.simulators import learned_simulator
from adhoc_torchrl.testing.play import team_states


def step_ms(simulator, states: torch.Tensor, actions: torch.Tensor, steps: int) -> float:
    """Milliseconds of one ``simulator.step`` on ``states``, over ``steps`` calls."""
    generator = torch.Generator().manual_seed(0)
    began = time.perf_counter()
    for _ in range(steps):
        simulator.step(states, actions, generator)
    return 1e3 * (time.perf_counter() - began) / steps


def draw_ms(simulator, states: torch.Tensor, steps: int) -> float:
    """Milliseconds of one draw of the teammates' actions on ``states``, over ``steps`` calls."""
    generator = torch.Generator().manual_seed(0)
    began = time.perf_counter()
    for _ in range(steps):
        simulator.teammates(states, generator)
    return 1e3 * (time.perf_counter() - began) / steps


def teammate_rows(sizes: list[int], batch: int, steps: int, rounds: int) -> None:
    """The teammates' draw of each ``learner.teammate_inputs`` kind, timed in turn."""
    print(f"{'N':>3} " + " ".join(f"{kind + ' ms':>14}" for kind in TEAMMATE_INPUT_KINDS)
          + " " + " ".join(f"{kind + '/thesis':>16}" for kind in TEAMMATE_INPUT_KINDS[1:]))
    for size in sizes:
        states = team_states(greedy, size, torch.Generator().manual_seed(size), batch=batch)[-batch:]
        torch.manual_seed(0)
        world = make_world_model("mse", size)
        simulators = {kind: learned_simulator(world, TeammateModel(size, inputs=kind)) for kind in TEAMMATE_INPUT_KINDS}
        for simulator in simulators.values():
            draw_ms(simulator, states, 3)
        times = {kind: [] for kind in TEAMMATE_INPUT_KINDS}
        for _ in range(rounds):
            for kind, simulator in simulators.items():
                times[kind].append(draw_ms(simulator, states, steps))
        median = {kind: statistics.median(ms) for kind, ms in times.items()}
        print(f"{size:>3} " + " ".join(f"{median[k]:>14.3f}" for k in TEAMMATE_INPUT_KINDS) + " "
              + " ".join(f"{median[k] / median['thesis']:>16.2f}" for k in TEAMMATE_INPUT_KINDS[1:]), flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", nargs="+", type=int, default=[10, 20])
    parser.add_argument("--batch", type=int, default=125, help="states per step (125: one root's trees)")
    parser.add_argument("--steps", type=int, default=200, help="steps per timing")
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    print(machine_line(), f"torch threads {args.threads}, batch {args.batch}")
    print(f"{'N':>3} {'world':<11} " + " ".join(f"{kind + ' ms':>14}" for kind in WORLD_INPUT_KINDS)
          + " " + " ".join(f"{kind + '/abs':>14}" for kind in WORLD_INPUT_KINDS[1:]))
    for size in args.sizes:
        generator = torch.Generator().manual_seed(size)
        states = team_states(greedy, size, generator, batch=args.batch)[-args.batch:]
        actions = torch.randint(4, (args.batch,), generator=generator)
        for world_model in WORLD_MODEL_KINDS:
            torch.manual_seed(0)
            teammates = TeammateModel(size)
            simulators = {kind: learned_simulator(make_world_model(world_model, size, inputs=kind), teammates)
                          for kind in WORLD_INPUT_KINDS}
            for simulator in simulators.values():  # compile (or load) the kernels before timing
                step_ms(simulator, states, actions, 3)
            times = {kind: [] for kind in WORLD_INPUT_KINDS}
            for _ in range(args.rounds):
                for kind, simulator in simulators.items():
                    times[kind].append(step_ms(simulator, states, actions, args.steps))
            median = {kind: statistics.median(ms) for kind, ms in times.items()}
            print(f"{size:>3} {world_model:<11} " + " ".join(f"{median[k]:>14.3f}" for k in WORLD_INPUT_KINDS) + " "
                  + " ".join(f"{median[k] / median['absolute']:>14.2f}" for k in WORLD_INPUT_KINDS[1:]), flush=True)
    teammate_rows(args.sizes, args.batch, args.steps, args.rounds)


if __name__ == "__main__":
    main()
