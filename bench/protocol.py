"""Wall time of the thesis's protocol per agent, team and world size, extrapolated
from a measured subset.

For each configuration it times a few training episodes and one evaluation on a
few start states with the real settings (1000 playouts, depth 10), then
extrapolates to the protocol: 200 training episodes and 3 evaluations of 100
episodes for agents that learn, one evaluation for those that do not. Evaluation
time is scaled linearly in the number of episodes (the planner's work per step
grows with the states it searches). Agents early in training play longer
episodes than trained ones, so the learning agents' figures lean high.

    PYTHONPATH=. python bench/protocol.py [--quick] [--agents ...] [--sizes ...] [--teams ...]
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from adhoc_torchrl.experiment.config import compose_config
from adhoc_torchrl.experiment.protocol import Experiment
from adhoc_torchrl.machine import machine_line

TRAIN_EPISODES, EVALUATIONS, EVAL_EPISODES = 200, 3, 100


def measure(agent: str, team: str, size: int, train_episodes: int, eval_episodes: int) -> dict:
    cfg = compose_config(
        f"agent={agent}", f"team={team}", f"world.size={size}", f"eval.episodes={eval_episodes}",
        f"train.evaluate_after=[{train_episodes}]", "logger.tensorboard=false",
    )
    with tempfile.TemporaryDirectory() as run_dir:
        experiment = Experiment(cfg, Path(run_dir), progress=False)
        began = time.perf_counter()
        for _ in range(train_episodes if experiment.agent.learns else 0):
            experiment.train_episode()
        per_episode = (time.perf_counter() - began) / train_episodes if experiment.agent.learns else 0.0
        evaluation = experiment.evaluate(train_episodes)["seconds"]
    per_evaluation = evaluation * EVAL_EPISODES / eval_episodes
    if experiment.agent.learns:
        total = TRAIN_EPISODES * per_episode + EVALUATIONS * per_evaluation
    else:
        total = per_evaluation
    return {"episode": per_episode, "evaluation": per_evaluation, "total": total}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", nargs="+", default=["mcts", "plastic", "plastic_nn", "dqn", "handcoded", "random"])
    parser.add_argument("--teams", nargs="+", default=["greedy", "aware"])
    parser.add_argument("--sizes", type=int, nargs="+", default=[5, 10, 20])
    parser.add_argument("--train-episodes", type=int, default=3, help="measured training episodes")
    parser.add_argument("--eval-episodes", type=int, default=10, help="measured evaluation episodes")
    parser.add_argument("--quick", action="store_true", help="greedy team, N = 5 and 10")
    args = parser.parse_args()
    print(machine_line(), flush=True)
    if args.quick:
        args.teams, args.sizes = ["greedy"], [5, 10]

    print(f"{'agent':<11} {'team':<7} {'N':>3} {'s/train ep':>10} {'s/eval(100)':>11} {'protocol min':>12}")
    grand = 0.0
    for team in args.teams:
        for size in args.sizes:
            for agent in args.agents:
                m = measure(agent, team, size, args.train_episodes, args.eval_episodes)
                grand += m["total"]
                print(f"{agent:<11} {team:<7} {size:>3} {m['episode']:>10.2f} {m['evaluation']:>11.1f} "
                      f"{m['total'] / 60:>12.1f}", flush=True)
    print(f"whole table (one job after another): {grand / 60:.0f} minutes; "
          f"with hydra/launcher=parallel (2 jobs): about {grand / 120:.0f} minutes")


if __name__ == "__main__":
    main()
