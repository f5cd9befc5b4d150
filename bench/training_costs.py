"""What a training episode costs besides its searches: the learner's epoch over the
replay buffer and the run checkpoint written after every episode.

A uniformly random ad hoc agent (about what ``mcts`` plays in training, where 90% of its
steps explore) plays ``--episodes`` episodes with the team; after each, the thesis's
learner (``OnlineLearner`` with the default ``LearnerConfig``: one epoch over the whole
buffer, batches of 64) learns from it, and the learner's state, buffer included, is
written as the protocol writes its checkpoint (``save_atomic``, flushed to disk). Both
grow with the buffer, so the learner's total over a run grows with the square of its
length. Prints a row every ``--every`` episodes and the totals.

    PYTHONPATH=. python bench/training_costs.py                  # 200 episodes at 20x20, greedy team
    PYTHONPATH=. python bench/training_costs.py --episodes 20    # a smoke run
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import torch

from adhoc_torchrl.experiment.checkpoint import save_atomic
from adhoc_torchrl.learning.learner import OnlineLearner
from adhoc_torchrl.machine import machine_line
from adhoc_torchrl.testing.play import random_play


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--size", type=int, default=20)
    parser.add_argument("--team", default="greedy")
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--every", type=int, default=20, help="print a row every this many episodes")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (training runs side by side use 1)")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    print(machine_line(), flush=True)
    print(f"N={args.size}, team {args.team}, {args.episodes} episodes, torch threads {torch.get_num_threads()}", flush=True)

    episodes = random_play(args.team, args.size, episodes=args.episodes, seed=0)  # [E, T]
    learner = OnlineLearner(args.size, seed=0)
    learn_s = save_s = 0.0
    updates = 0
    print("episode | transitions | updates | learn s (this episode) | checkpoint s | checkpoint MB", flush=True)
    with tempfile.TemporaryDirectory() as scratch:
        path = Path(scratch) / "checkpoint.pt"
        for k in range(args.episodes):
            began = time.perf_counter()
            metrics = learner.observe(episodes[k : k + 1])
            learned = time.perf_counter() - began
            began = time.perf_counter()
            save_atomic(path, {"learner": learner.state_dict()})
            saved = time.perf_counter() - began
            learn_s, save_s, updates = learn_s + learned, save_s + saved, updates + int(metrics["data/updates"])
            if (k + 1) % args.every == 0 or k + 1 == args.episodes:
                print(f"{k + 1} | {len(learner.buffer)} | {int(metrics['data/updates'])} | {learned:.2f} | "
                      f"{saved:.3f} | {path.stat().st_size / 2**20:.1f}", flush=True)
    print(f"total over {args.episodes} episodes: learner {learn_s:.0f} s ({updates} updates, "
          f"{1e3 * learn_s / max(updates, 1):.2f} ms each), checkpoints {save_s:.1f} s "
          f"({save_s / max(learn_s + save_s, 1e-9):.1%} of the two)", flush=True)


if __name__ == "__main__":
    main()
