"""Does the planner play as well with bfloat16 networks?

For each agent, team and world size: one run of the protocol with the planner
in fp32, trained for ``--train`` episodes, then evaluated twice on the same
evaluation start states with the same seeds and the same trained models: once
with the planner's networks in fp32, once with its bf16 copies
(``planner.precision=bf16``). Only the precision of the search's forward
passes differs, so the difference of the two scores is the precision's effect
on play. The noise it stands next to: a third evaluation in fp32 whose search
draws from another seed (same models, same start states), and the 90%
t-intervals.

    PYTHONPATH=. python bench/precision_play.py [--agents mcts plastic_nn] [--sizes 10] [--teams greedy]
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from adhoc_torchrl.agents.registry import make_agent
from adhoc_torchrl.experiment.config import compose_config
from adhoc_torchrl.experiment.protocol import Experiment
from adhoc_torchrl.machine import machine_line


def paired(agent: str, team: str, size: int, train: int, episodes: int) -> dict:
    overrides = [f"agent={agent}", f"team={team}", f"world.size={size}", f"eval.episodes={episodes}",
                 f"train.evaluate_after=[{train}]", "logger.tensorboard=false"]
    with tempfile.TemporaryDirectory() as run_dir:
        experiment = Experiment(compose_config(*overrides, "planner.precision=fp32"), Path(run_dir), progress=False)
        for _ in range(train):
            experiment.train_episode()
        trained = experiment.agent.state_dict()
        row = {}
        for name, precision in (("fp32", "fp32"), ("bf16", "bf16"), ("fp32 reseeded", "fp32")):
            cfg = compose_config(*overrides, f"planner.precision={precision}")
            experiment.agent = make_agent(cfg, experiment.env)
            experiment.agent.load_state_dict(trained)  # the same models and the same agent stream...
            if name == "fp32 reseeded":  # ...but for the control's
                experiment.agent.generator.manual_seed(12345)
            row[name] = experiment.evaluate(train)
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", nargs="+", default=["mcts", "plastic_nn"])
    parser.add_argument("--teams", nargs="+", default=["greedy"])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10])
    parser.add_argument("--train", type=int, default=50, help="training episodes before the evaluations")
    parser.add_argument("--episodes", type=int, default=100, help="evaluation episodes")
    args = parser.parse_args()
    print(machine_line(), flush=True)
    print(f"{'agent':<11} {'team':<7} {'N':>3} {'fp32 steps [90% CI]':>24} {'bf16 steps [90% CI]':>24} "
          f"{'fp32, other seed':>24} {'s fp32':>7} {'s bf16':>7}", flush=True)
    for team in args.teams:
        for size in args.sizes:
            for agent in args.agents:
                row = paired(agent, team, size, args.train, args.episodes)
                cells = [f"{r['mean']:.2f} [{r['low']:.2f}, {r['high']:.2f}]" for r in row.values()]
                print(f"{agent:<11} {team:<7} {size:>3} {cells[0]:>24} {cells[1]:>24} {cells[2]:>24} "
                      f"{row['fp32']['seconds']:>7.0f} {row['bf16']['seconds']:>7.0f}", flush=True)


if __name__ == "__main__":
    main()
