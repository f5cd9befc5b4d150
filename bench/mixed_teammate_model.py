"""How one shared teammate network copes with a mixed team, against one network per slot.

For a team, 200 training episodes of random ad hoc play (up to 100 steps each,
seeded) train the teammate model (``learner.teammate_model=shared`` and ``per_slot``,
10 epochs), scored on 100 held-out episodes of the same play: per teammate slot, the
top-1 accuracy and the mean log-likelihood of the actions the teammates took. The
deterministic greedy and aware members are predictable; the probabilistic one's
ceiling is its own randomness.

    PYTHONPATH=. python bench/mixed_teammate_model.py [--size 10] [--members greedy aware probabilistic]
"""
from __future__ import annotations

import argparse

import torch

from adhoc_torchrl.learning.buffer import rollout_transitions
from adhoc_torchrl.learning.config import LearnerConfig
from adhoc_torchrl.learning.learner import OnlineLearner
from adhoc_torchrl.machine import machine_line
from adhoc_torchrl.testing.play import random_play


def slot_scores(learner: OnlineLearner, held_out) -> tuple[list[float], list[float]]:
    with torch.no_grad():
        log_probs = learner.teammate_model.logits(held_out["positions"]).log_softmax(-1)  # [n, 3, 4]
    actions = held_out["next", "teammate_action"]  # [n, 3]
    accuracy = (log_probs.argmax(-1) == actions).float().mean(0)
    likelihood = log_probs.gather(-1, actions.unsqueeze(-1)).squeeze(-1).mean(0)
    return accuracy.tolist(), likelihood.tolist()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=10)
    parser.add_argument("--members", nargs=3, default=["greedy", "aware", "probabilistic"])
    args = parser.parse_args()
    print(machine_line(), flush=True)
    torch.set_num_threads(1)
    team = f"mixed team.members={args.members}"
    train = random_play("mixed", args.size, episodes=200, seed=0, max_steps=100, team_options={"members": args.members})
    held_out = rollout_transitions(random_play("mixed", args.size, episodes=100, seed=1, max_steps=100,
                                               team_options={"members": args.members}))
    print(f"{team}, N = {args.size}: {len(held_out)} held-out transitions; per slot (predators 1, 2, 3)")
    for kind in ("shared", "per_slot"):
        learner = OnlineLearner(args.size, LearnerConfig(teammate_model=kind, epochs=10), seed=0)
        learner.observe(train)
        accuracy, likelihood = slot_scores(learner, held_out)
        print(f"{kind:>9}: accuracy " + " / ".join(f"{a:.3f}" for a in accuracy)
              + "   log-likelihood " + " / ".join(f"{v:.3f}" for v in likelihood), flush=True)


if __name__ == "__main__":
    main()
