"""What each world-model input kind (``learner.world_inputs``) costs a simulated step, and each
teammate input kind (``learner.teammate_inputs``) the teammates' draw.

The learned simulator's step (``planning/simulators.learned_simulator``: the teammate
model, then the world model and its capture head, compiled where numba runs, as the
planner calls it) on ``--batch`` crowded states of greedy play, for each input kind and
world model kind, the kinds timed in turn within each of ``--rounds`` rounds so that a
noisy machine slows them alike. Untrained models: the cost does not depend on the weights.
Prints the median milliseconds per step of each kind and its ratio to ``absolute`` (the
thesis's), with one more column for the egocentric model whose prey network is
``--prey-hidden`` units wide (``learner.prey_hidden``, ``mcts_plus``'s 16); then, the same way, the milliseconds of the teammates' draw (``simulator.teammates``)
of each teammate input kind and its ratio to ``thesis``.

    PYTHONPATH=. python bench/world_inputs_cost.py [--sizes 10 20] [--batch 125] [--threads 1] [--prey-hidden 16]
"""
from __future__ import annotations

import argparse
import statistics
import time
from functools import partial
from typing import Callable

import torch

from adhoc_torchrl.envs.teams import greedy
from adhoc_torchrl.learning.config import TEAMMATE_INPUT_KINDS, WORLD_INPUT_KINDS, WORLD_MODEL_KINDS
from adhoc_torchrl.learning.teammate_model import TeammateModel
from adhoc_torchrl.learning.world_models import make_world_model
from adhoc_torchrl.machine import machine_line
from adhoc_torchrl.planning.simulators import learned_simulator
from adhoc_torchrl.testing.play import team_states


def call_ms(call: Callable[[torch.Generator], object], calls: int) -> float:
    """Milliseconds of one ``call(generator)``, over ``calls`` calls."""
    generator = torch.Generator().manual_seed(0)
    began = time.perf_counter()
    for _ in range(calls):
        call(generator)
    return 1e3 * (time.perf_counter() - began) / calls


def medians_in_turn(calls: dict[str, Callable[[torch.Generator], object]], steps: int, rounds: int) -> dict[str, float]:
    """Each call's median milliseconds over ``rounds`` rounds, the calls timed in turn within
    each round (so that a noisy machine slows them alike), after a warm-up that compiles
    or loads the kernels."""
    for call in calls.values():
        call_ms(call, 3)
    times = {name: [] for name in calls}
    for _ in range(rounds):
        for name, call in calls.items():
            times[name].append(call_ms(call, steps))
    return {name: statistics.median(ms) for name, ms in times.items()}


def teammate_rows(sizes: list[int], batch: int, steps: int, rounds: int) -> None:
    """The teammates' draw of each ``learner.teammate_inputs`` kind, timed in turn."""
    print(f"{'N':>3} " + " ".join(f"{kind + ' ms':>14}" for kind in TEAMMATE_INPUT_KINDS)
          + " " + " ".join(f"{kind + '/thesis':>16}" for kind in TEAMMATE_INPUT_KINDS[1:]))
    for size in sizes:
        states = team_states(greedy, size, torch.Generator().manual_seed(size), batch=batch)[-batch:]
        torch.manual_seed(0)
        world = make_world_model("mse", size)
        draws = {kind: partial(learned_simulator(world, TeammateModel(size, inputs=kind)).teammates, states)
                 for kind in TEAMMATE_INPUT_KINDS}
        median = medians_in_turn(draws, steps, rounds)
        print(f"{size:>3} " + " ".join(f"{median[k]:>14.3f}" for k in TEAMMATE_INPUT_KINDS) + " "
              + " ".join(f"{median[k] / median['thesis']:>16.2f}" for k in TEAMMATE_INPUT_KINDS[1:]), flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", nargs="+", type=int, default=[10, 20])
    parser.add_argument("--batch", type=int, default=125, help="states per step (125: one root's trees)")
    parser.add_argument("--steps", type=int, default=200, help="steps per timing")
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--prey-hidden", type=int, default=16, help="the narrow prey network's width")
    args = parser.parse_args()
    narrow = f"ego/prey {args.prey_hidden}"
    kinds = [*WORLD_INPUT_KINDS, narrow]
    torch.set_num_threads(args.threads)
    print(machine_line(), f"torch threads {args.threads}, batch {args.batch}")
    print(f"{'N':>3} {'world':<11} " + " ".join(f"{kind + ' ms':>16}" for kind in kinds)
          + " " + " ".join(f"{kind + '/abs':>16}" for kind in kinds[1:]))
    for size in args.sizes:
        generator = torch.Generator().manual_seed(size)
        states = team_states(greedy, size, generator, batch=args.batch)[-args.batch:]
        actions = torch.randint(4, (args.batch,), generator=generator)
        for world_model in WORLD_MODEL_KINDS:
            torch.manual_seed(0)
            teammates = TeammateModel(size)
            models = {kind: make_world_model(world_model, size, inputs=kind) for kind in WORLD_INPUT_KINDS}
            models[narrow] = make_world_model(world_model, size, inputs="egocentric", prey_hidden=args.prey_hidden)
            steps = {kind: partial(learned_simulator(model, teammates).step, states, actions)
                     for kind, model in models.items()}
            median = medians_in_turn(steps, args.steps, args.rounds)
            print(f"{size:>3} {world_model:<11} " + " ".join(f"{median[k]:>16.3f}" for k in kinds) + " "
                  + " ".join(f"{median[k] / median['absolute']:>16.2f}" for k in kinds[1:]), flush=True)
    teammate_rows(args.sizes, args.batch, args.steps, args.rounds)


if __name__ == "__main__":
    main()
