"""What learning the leaf value (``planner.value_weight`` > 0) adds to training's learning time.

Replays a run's first ``--episodes`` episodes (from its checkpoint's buffer) through a fresh
``OnlineLearner`` (the world and teammate models, as every learning agent learns them) and a
fresh ``ValueLearner``, one episode after the other, and times each one's ``learn`` side by
side in this process: the ratio is the value's cost against the models'.

    PYTHONPATH=. python bench/value_cost.py RUN_DIR [--episodes 50]
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch

from adhoc_torchrl.experiment.checkpoint import CHECKPOINT
from adhoc_torchrl.learning.config import LearnerConfig
from adhoc_torchrl.learning.learner import OnlineLearner
from adhoc_torchrl.learning.value import ValueLearner, episodes_of
from adhoc_torchrl.machine import machine_line


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a learning agent's run directory, with its checkpoint")
    parser.add_argument("--episodes", type=int, default=50)
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(machine_line(), flush=True)
    state = torch.load(args.run / CHECKPOINT, map_location="cpu", weights_only=False)
    cfg = state["config"]
    size, config = int(cfg["world"]["size"]), LearnerConfig(**cfg["learner"])
    episodes = episodes_of(state["agent"]["learner"]["transitions"])[: args.episodes]
    models = OnlineLearner(size, config, seed=int(cfg["seed"]))
    value = ValueLearner.of_learner(size, config, int(cfg["planner"]["depth"]), int(cfg["seed"]))
    spent = {"models": 0.0, "value": 0.0}
    for episode in episodes:
        for name, learner in (("models", models), ("value", value)):
            began = time.perf_counter()
            learner.learn(episode)
            spent[name] += time.perf_counter() - began
    print(f"{args.run.name}: {len(episodes)} episodes, {sum(e.shape[0] for e in episodes)} transitions; "
          f"models {spent['models']:.1f} s, value {spent['value']:.1f} s: "
          f"the value adds {spent['value'] / spent['models']:.2f}x the models' learning time", flush=True)


if __name__ == "__main__":
    main()
