"""How close each kind of teammate input lets the teammate model come to the true team.

For each run directory given (its ``checkpoint.pt``: a learning agent's replay buffer, the
states it met in training and what its teammates did there), a fresh ``TeammateModel`` of
each kind in ``learner.teammate_inputs`` learns from the first 80% of the buffer (Adam,
``learner.lr``, batches of ``learner.batch_size``, ``--epochs`` passes) and is scored on
the last 20% against the run's true team: the KL (nats per teammate action) from the
team's action distribution (its rule with its random choices taken as a distribution,
``truth.team_action_shares``) and the share of actions whose most likely move the team can
take. Three weight seeds per kind; the same held-out states for every kind.

    PYTHONPATH=. python bench/teammate_inputs.py RUN_DIR [RUN_DIR ...] [--epochs 20] [--seeds 3]
"""
from __future__ import annotations

import argparse
from pathlib import Path

import torch
import torch.nn.functional as F

from adhoc_torchrl.envs.registry import make_team
from adhoc_torchrl.experiment.truth import scores_against_shares, team_action_shares
from adhoc_torchrl.learning.config import TEAMMATE_INPUT_KINDS
from adhoc_torchrl.learning.teammate_model import TeammateModel
from adhoc_torchrl.machine import machine_line

TRAIN_SHARE = 0.8
TEAM_DRAWS = 256


def fitted(kind: str, positions: torch.Tensor, actions: torch.Tensor, size: int, learner: dict, epochs: int,
           seed: int) -> TeammateModel:
    """A fresh model of ``kind`` after ``epochs`` shuffled passes over (positions [n, 5, 2], actions [n, 3])."""
    torch.manual_seed(seed)
    model = TeammateModel(size, learner["hidden"], learner["teammate_model"], kind)
    optimizer = torch.optim.Adam(model.parameters(), learner["lr"])
    for _ in range(epochs):
        for batch in torch.randperm(positions.shape[0]).split(learner["batch_size"]):
            loss = F.cross_entropy(model.logits(positions[batch]).flatten(0, 1), actions[batch].flatten())
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
    return model


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--epochs", type=int, default=20)
    parser.add_argument("--seeds", type=int, default=3)
    args = parser.parse_args()
    print(machine_line(), flush=True)
    torch.set_num_threads(1)
    print("| run | states | inputs | KL | top move the team can take |")
    print("| --- | ---: | --- | --- | --- |")
    for run in args.runs:
        state = torch.load(run / "checkpoint.pt", map_location="cpu", weights_only=False)
        config, transitions = state["config"], state["agent"]["learner"]["transitions"]
        size = config["world"]["size"]
        team = make_team(config["team"]["name"], **{k: v for k, v in config["team"].items() if k != "name"})
        positions, actions = transitions["positions"].long(), transitions["next", "teammate_action"].long()
        cut = int(TRAIN_SHARE * positions.shape[0])
        truth = team_action_shares(team, positions[cut:], size, TEAM_DRAWS, torch.Generator().manual_seed(0))
        for kind in TEAMMATE_INPUT_KINDS:
            measured = [scores_against_shares(
                fitted(kind, positions[:cut], actions[:cut], size, config["learner"], args.epochs, seed),
                positions[cut:], truth) for seed in range(args.seeds)]
            kl = " / ".join(f"{m['teammate_kl']:.3f}" for m in measured)
            hit = " / ".join(f"{m['teammate_top_hit']:.3f}" for m in measured)
            print(f"| {run.name} | {positions.shape[0]} | `{kind}` | {kl} | {hit} |", flush=True)


if __name__ == "__main__":
    main()
