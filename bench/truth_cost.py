"""Seconds the models-against-the-truth measures take per checkpoint (experiment/truth.py).

For each world size, team and world model, the ``mcts`` agent's models as it starts (the
cost does not depend on the weights) are measured on ``eval.truth_states`` (1000) state and
joint-action pairs of random ad hoc play with the team, with the default draws and samples,
twice (the first call also builds the team's tables). Prints one row per configuration: the
seconds of the teammate part, of the world and capture part, and of the whole second call.

    PYTHONPATH=. python bench/truth_cost.py [--sizes 10 20] [--threads 1]
"""
from __future__ import annotations

import argparse
import time

import torch

from adhoc_torchrl.agents.registry import make_agent
from adhoc_torchrl.envs.adhoc_env import AdHocEnv
from adhoc_torchrl.experiment.config import compose_config
from adhoc_torchrl.experiment.truth import PlayedTransitions, measure, truth_stream
from adhoc_torchrl.learning.buffer import rollout_transitions
from adhoc_torchrl.machine import machine_line
from adhoc_torchrl.testing.play import random_play
from adhoc_torchrl.agents.base import PlannedModels


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", nargs="+", type=int, default=[10, 20])
    parser.add_argument("--teams", nargs="+", default=["greedy", "aware"])
    parser.add_argument("--world-models", nargs="+", default=["mse", "categorical"])
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    print(machine_line(), f"torch threads {args.threads}")
    print(f"{'N':>3} {'team':<7} {'world':<11} {'states':>6} {'teammate s':>10} {'world s':>8} {'total s':>8}")
    for size in args.sizes:
        for team in args.teams:
            for world_model in args.world_models:
                cfg = compose_config("agent=mcts", f"team={team}", f"world.size={size}", f"learner.world_model={world_model}")
                env = AdHocEnv(team, size=size)
                models = make_agent(cfg, env).planned_models()
                played = PlayedTransitions()
                played(rollout_transitions(random_play(team, size, 20, seed=0, max_steps=100)))
                settings = cfg.eval
                times = []
                for part in (models, PlannedModels(teammates=models.teammates), PlannedModels(world=models.world), models):
                    began = time.perf_counter()
                    scores = measure(part, played, env.current_team, size, env.prey_can_stay, states=settings.truth_states,
                                     team_draws=settings.truth_team_draws, world_samples=settings.truth_world_samples,
                                     generator=truth_stream(0, 1))
                    times.append(time.perf_counter() - began)
                print(f"{size:>3} {team:<7} {world_model:<11} {int(scores['states']):>6} {times[1]:>10.2f} {times[2]:>8.2f}"
                      f" {times[3]:>8.2f}")


if __name__ == "__main__":
    main()
