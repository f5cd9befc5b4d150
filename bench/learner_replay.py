"""What the learner's settings do to its models, measured against the truth on one run's own data.

For each run directory given (its ``checkpoint.pt``: a learning agent's replay buffer, its
episodes in the order they came), fresh learners (``OnlineLearner``, the run's seed and
learner settings) learn from those same episodes in the same order, as the run's learner
did: after each episode, ``learner.epochs`` passes over the data so far. One learner keeps
the run's settings (with the changes of ``--base``, if any); each of the others changes one
more (``--variants``). After each episode
count of ``--after`` every learner's models are scored against the run's true team and
the rules (``experiment.truth``) on states the true team visits (random starts and 12 steps
of its play with the team's joint action, predator 0's move random:
``testing.play.team_joint_actions``): the teammate model's KL and top hit, the world model's total variation and
floored KL, and the capture head's error.

The data is held fixed: what differs between the rows is how the models learn from it, not
what the agent, planning with them, went on to collect. It screens learner settings for a
run in play; it does not replace one.

    PYTHONPATH=. python bench/learner_replay.py RUN_DIR [RUN_DIR ...] [--base epochs=1] [--variants epochs=3 lr=0.0003] [--after 50 200]
"""
from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import torch
from omegaconf import OmegaConf

from adhoc_torchrl.envs.registry import make_team
from adhoc_torchrl.experiment.schedule import team_options
from adhoc_torchrl.experiment.truth import teammate_scores, world_scores
from adhoc_torchrl.learning.config import LearnerConfig
from adhoc_torchrl.learning.learner import OnlineLearner
from adhoc_torchrl.machine import machine_line
from adhoc_torchrl.testing.play import team_joint_actions

TEAM_DRAWS = 256
WORLD_SAMPLES = 64  # the mse model is deterministic: one draw would do; the categorical one needs a few dozen
COLUMNS = ("run", "learner", "after", "teammate KL", "top hit", "world TV", "world KL", "capture error", "learner s")
LEFT = 2  # the first two columns are text, the rest numbers (right-aligned)


def row(cells) -> str:
    return "| " + " | ".join(map(str, cells)) + " |"


def episodes_of(transitions) -> list:
    """The buffer's transitions [n] cut at each ``done`` into the episodes they came in."""
    ends = (transitions["next", "done"].view(-1).nonzero().view(-1) + 1).tolist()
    starts = [0, *ends[:-1]]
    return [transitions[start:end] for start, end in zip(starts, ends)]


def variant(config: LearnerConfig, change: str) -> LearnerConfig:
    """``config`` with one ``key=value`` change, the value read as the field's type."""
    key, _, value = change.partition("=")
    fields = {field.name: field for field in dataclasses.fields(config)}
    if key not in fields or not value:
        raise SystemExit(f"{change!r} is not KEY=VALUE with KEY one of {', '.join(fields)}")
    try:
        return dataclasses.replace(config, **{key: type(getattr(config, key))(value)})
    except ValueError as error:  # a value of the wrong type, or one the setting's check refuses
        raise SystemExit(f"{change!r}: {error}") from None


def replay(run: Path, base_changes: list[str], variants: list[str], after: list[int], starts: int) -> None:
    """The table's rows of one run directory: its data, each learner setting, each checkpoint."""
    state = torch.load(run / "checkpoint.pt", map_location="cpu", weights_only=False)
    config = state["config"]
    size, seed = config["world"]["size"], config["seed"]
    team = make_team(config["team"]["name"], **team_options(OmegaConf.create(config)))
    episodes = episodes_of(state["agent"]["learner"]["transitions"].exclude("index"))
    generator = torch.Generator().manual_seed(0)
    positions, joint = team_joint_actions(team, size, generator, batch=starts, steps=12)  # [B, 5, 2], [B, 4]
    base = LearnerConfig(**config["learner"])
    for change in base_changes:
        base = variant(base, change)
    learners = [("base", base), *((change, variant(base, change)) for change in variants)]  # every change checked first
    for change, learner_config in learners:
        learner = OnlineLearner(size, learner_config, seed=seed)
        seconds = 0.0
        for count, episode in enumerate(episodes[: max(after)], start=1):
            start = time.perf_counter()
            learner.learn(episode)
            seconds += time.perf_counter() - start
            if count not in after:
                continue
            scoring = torch.Generator().manual_seed(1)
            with torch.no_grad():
                mates = teammate_scores(learner.teammate_model, team, positions, size, TEAM_DRAWS, scoring)
                world = world_scores(learner.world_model, positions, joint, size, config["world"]["prey_can_stay"],
                                     WORLD_SAMPLES, scoring)
            print(row([run.name, change, count, f"{mates['teammate_kl']:.3f}", f"{mates['teammate_top_hit']:.3f}",
                       f"{world['world_tv']:.3f}", f"{world['world_kl']:.2f}", f"{world['capture_error']:.3f}", f"{seconds:.0f}"]),
                  flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--base", nargs="*", default=[], help="changes to the run's learner settings for every row, KEY=VALUE")
    parser.add_argument("--variants", nargs="*", default=["epochs=3"], help="one learner setting changed per row, KEY=VALUE")
    parser.add_argument("--after", nargs="+", type=int, default=[50, 200])
    parser.add_argument("--states", type=int, default=300, help="starts of the team's play to score on (13 states each)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(machine_line(), row(COLUMNS), row(["---"] * LEFT + ["---:"] * (len(COLUMNS) - LEFT)), sep="\n", flush=True)
    for run in args.runs:
        replay(run, args.base, args.variants, args.after, args.states)


if __name__ == "__main__":
    main()
