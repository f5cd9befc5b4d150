"""Learning curves of the ad hoc agent's models under random ad hoc play.

For each team and world size, a uniformly random ad hoc agent plays episodes
with the team; after each episode the learner updates its models
(``OnlineLearner.observe``). After the listed episode counts the models are
scored on held-out transitions from other episodes of the same play
(``model_metrics``). Prints one table row per (team, size, world model, episodes).

    python bench/model_learning.py            # both teams, N = 5, 10, 20, after 1/10/50/200 episodes
    python bench/model_learning.py --quick    # N = 5, 10, after 1/10/50 episodes
"""
from __future__ import annotations

import argparse
import time

import torch

from adhoc_torchrl.learning.buffer import rollout_transitions
from adhoc_torchrl.learning.learner import LearnerConfig, OnlineLearner
from adhoc_torchrl.machine import machine_line
from adhoc_torchrl.testing.play import random_play

COLUMNS = (  # name, width, format of a value
    ("team", 7, "<"), ("N", 3, ">"), ("model", 11, "<"), ("episodes", 8, ">"), ("transitions", 11, ">"),
    ("tm_acc", 6, ">.3f"), ("tm_loglik", 9, ">.3f"), ("pred_exact", 10, ">.3f"), ("prey_exact", 10, ">.3f"),
    ("repaired", 8, ">.3f"), ("capt_acc", 8, ">.3f"), ("capt_recall", 11, ">"), ("seconds", 7, ">.1f"),
)


def format_row(values) -> str:
    return " ".join(format(value, f"{spec[0]}{width}{spec[1:]}") for (_, width, spec), value in zip(COLUMNS, values))


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--teams", nargs="+", default=["greedy", "aware"])
    parser.add_argument("--sizes", nargs="+", type=int, default=[5, 10, 20])
    parser.add_argument("--episodes", nargs="+", type=int, default=[1, 10, 50, 200])
    parser.add_argument("--world-models", nargs="+", default=["mse", "categorical"])
    parser.add_argument("--data", default="episode", choices=["episode", "buffer"],
                        help="train on the last episode (default: fits a few minutes) or the whole buffer")
    parser.add_argument("--batch-size", type=int, default=64)
    parser.add_argument("--capture-weight", type=float, default=LearnerConfig.capture_weight)
    parser.add_argument("--held-out", type=int, default=20, help="episodes of held-out transitions")
    parser.add_argument("--max-steps", type=int, default=500)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--quick", action="store_true", help="N = 5, 10; after 1, 10, 50 episodes; 10 held-out episodes")
    args = parser.parse_args()
    if args.quick:
        args.sizes, args.episodes, args.held_out = [5, 10], [1, 10, 50], 10
    return args


def main() -> None:
    args = parse_args()
    print(machine_line(), flush=True)
    torch.set_num_threads(1)
    regime = "each update on the last episode alone" if args.data == "episode" else "each update on every transition so far"
    print(f"data regime: {args.data} ({regime}; the protocol's default is learner.data=buffer)")
    print(f"data={args.data} batch_size={args.batch_size} capture_weight={args.capture_weight} max_steps={args.max_steps} seed={args.seed} "
          f"held_out={args.held_out} episodes")
    print(" ".join(format(name, f"{spec[0]}{width}") for name, width, spec in COLUMNS))
    for team in args.teams:
        for size in args.sizes:
            played = random_play(team, size, max(args.episodes), args.seed, args.max_steps)
            held = rollout_transitions(random_play(team, size, args.held_out, args.seed + 1, args.max_steps))
            for kind in args.world_models:
                config = LearnerConfig(
                    world_model=kind, data=args.data, batch_size=args.batch_size, capture_weight=args.capture_weight
                )
                learner = OnlineLearner(size, config, seed=args.seed)
                start = time.perf_counter()
                for episode in range(max(args.episodes)):
                    learned = learner.observe(played[episode])
                    if episode + 1 in args.episodes:
                        m = learner.evaluate(held)
                        recall = f"{m['capture/recall']:.3f}" if "capture/recall" in m else "-"
                        row = (team, size, kind, episode + 1, int(learned["data/transitions"]), m["teammate/accuracy"],
                               m["teammate/log_likelihood"], m["world/predator_exact"], m["world/prey_exact"],
                               m["world/repaired"], m["capture/accuracy"], recall, time.perf_counter() - start)
                        print(format_row(row), flush=True)


if __name__ == "__main__":
    main()
