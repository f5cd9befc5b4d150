"""Does planning with the true models beat the all-hand-coded team?

Scores ``agent=plastic`` (UCT over the true rules and team) and ``agent=handcoded``
(the team's own rule in the ad hoc slot) with each team on the same evaluation
start states, through the training script's own config and evaluation. Prints
mean steps to capture with 90% t-intervals, capped episodes, and whether the
intervals overlap.

    PYTHONPATH=. python bench/plastic_vs_handcoded.py --teams greedy aware --sizes 5 10 20 [--rollout team]
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from adhoc_torchrl.experiment.config import compose_config
from adhoc_torchrl.experiment.protocol import Experiment
from adhoc_torchrl.machine import machine_line


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--teams", nargs="+", default=["greedy", "aware"])
    parser.add_argument("--sizes", type=int, nargs="+", default=[5, 10, 20])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--playouts", type=int, default=1000)
    parser.add_argument("--depth", type=int, default=10)
    parser.add_argument("--rollout", choices=["random", "team"], default="random")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    print(machine_line(), flush=True)
    for team, size in ((team, size) for team in args.teams for size in args.sizes):
        scores = {}
        for agent in ("handcoded", "plastic"):
            cfg = compose_config(
                f"agent={agent}", f"team={team}", f"world.size={size}", f"eval.episodes={args.episodes}",
                f"seed={args.seed}", f"planner.playouts={args.playouts}", f"planner.depth={args.depth}",
                f"planner.rollout={args.rollout}", "logger.tensorboard=false",
            )
            with tempfile.TemporaryDirectory() as run_dir:
                score = Experiment(cfg, Path(run_dir), progress=False).evaluate(0)
            scores[agent] = score
            print(f"{team:6s} N={size:2d} {agent:9s} {score['mean']:6.1f} [{score['low']:6.1f}, {score['high']:6.1f}]  "
                  f"capped {score['capped']}/{score['episodes']}  [{score['seconds']:.0f} s]", flush=True)
        apart = scores["plastic"]["high"] < scores["handcoded"]["low"]
        print(f"{team:6s} N={size:2d} plastic {'beats' if apart else 'does not clearly beat'} the all-{team} team "
              f"(90% intervals {'apart' if apart else 'overlap'})", flush=True)


if __name__ == "__main__":
    main()
