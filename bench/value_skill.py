"""How well the leaf value (``planner.value_weight`` > 0) predicts returns it has not learned from.

Replays a run's episodes (from its checkpoint's buffer) through a fresh ``ValueLearner``, one
after the other as a run learns them, and scores each episode before learning it: the
value's squared error on every (state, horizon) whose return is known, against a state-blind
value's (the mean return of each horizon over the episodes before). Printed every 25
episodes: the skill so far, 1 - the value's summed error / the blind one's (above 0: better
than knowing nothing of the state).

    PYTHONPATH=. python bench/value_skill.py RUN_DIR [RUN_DIR ...]
"""
from __future__ import annotations

import argparse
from pathlib import Path

import torch

from adhoc_torchrl.experiment.checkpoint import CHECKPOINT
from adhoc_torchrl.learning.config import LearnerConfig
from adhoc_torchrl.learning.value import ValueLearner, episodes_of, steps_to_end, value_targets
from adhoc_torchrl.machine import machine_line


def skill(run: Path, every: int = 25) -> None:
    """Print the value's held-out skill over ``run``'s episodes, every ``every`` episodes."""
    state = torch.load(run / CHECKPOINT, map_location="cpu", weights_only=False)
    cfg = state["config"]
    size, config, horizon = int(cfg["world"]["size"]), LearnerConfig(**cfg["learner"]), int(cfg["planner"]["depth"])
    value = ValueLearner.of_learner(size, config, horizon, int(cfg["seed"]))
    steps = torch.arange(1, horizon + 1)  # [H]
    sums, counts = torch.zeros(horizon), torch.zeros(horizon)  # known returns per horizon so far
    errors = {"value": 0.0, "blind": 0.0}
    for k, episode in enumerate(episodes_of(state["agent"]["learner"]["transitions"]), start=1):
        ends = steps_to_end(episode)
        target, known = value_targets(ends.get("to_go").unsqueeze(1), ends.get("captured").unsqueeze(1), steps)  # [T, H]
        if k > 1:
            with torch.no_grad():
                predicted = value.model(ends.get("positions"))
            blind = (sums / counts.clamp(min=1)).expand_as(target)
            errors["value"] += float(((predicted - target).square() * known).sum())
            errors["blind"] += float(((blind - target).square() * known).sum())
        sums, counts = sums + (target * known).sum(0), counts + known.sum(0)
        value.learn(episode)
        if k % every == 0:
            print(f"{run.name}: after {k} episodes, skill so far {1 - errors['value'] / errors['blind']:+.3f}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path, nargs="+", help="learning agents' run directories, with their checkpoints")
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(machine_line(), flush=True)
    for run in args.runs:
        skill(run)


if __name__ == "__main__":
    main()
