"""The learned simulator's batch-100 decision, this checkout against another commit.

    PYTHONPATH=. python bench/planner_against.py 1f119a7 [--sizes 10 20] [--rounds 2]

The same work done by two versions of the code: each version (this tree, and the
commit checked out in a temporary git worktree) fits the ``mcts`` agent's models the
same way (a categorical world model and a teammate model, 10 epochs over 200
random-play episodes of up to 100 steps, seed 0: ``bench/planner.py``'s models) and
then searches the same 100 states from all-greedy play as ``MCTSPolicy`` does, with its
own default planner settings (this tree: its networks in ``planner.precision``, bf16;
a commit before that setting: fp32). Each (version, size) runs in a child process of
its own, the versions taking turns ``--rounds`` times so that a busy machine slows both
alike; a child times three searches and keeps the fastest. Prints ms per decision and
the ratio.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def play_of_this_tree():
    """``random_play`` of the version in the working directory: ``adhoc_torchrl.testing.play``,
    or for a commit from before that module, the same function in its ``tests/play.py``."""
    try:
        from adhoc_torchrl.testing.play import random_play
    except ImportError:
        import importlib.util

        spec = importlib.util.spec_from_file_location("play", Path.cwd() / "tests" / "play.py")
        play = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(play)
        random_play = play.random_play
    return random_play


def child(size: int) -> None:
    """Run inside one version's tree: print that version's ms per batch-100 decision as JSON."""
    import torch

    from adhoc_torchrl.envs.rules import sample_start_positions, transition
    from adhoc_torchrl.envs.teams import greedy
    from adhoc_torchrl.learning.learner import LearnerConfig, OnlineLearner
    from adhoc_torchrl.planning.policy import MCTSPolicy, PlannerConfig
    from adhoc_torchrl.planning.search import uct_search
    from adhoc_torchrl.planning.simulators import learned_simulator

    random_play = play_of_this_tree()
    torch.set_num_threads(1)
    config = PlannerConfig()
    learner = OnlineLearner(size, LearnerConfig(world_model="categorical", epochs=10), seed=0)
    learner.observe(random_play("greedy", size, episodes=200, seed=0, max_steps=100))
    models = (learner.world_model, learner.teammate_model)
    try:  # the planner's own copies of the networks, where this version has them
        from adhoc_torchrl.learning.precision import planner_models

        models = planner_models(config.precision, *models)
    except ImportError:
        pass
    simulator = learned_simulator(*models)
    g = torch.Generator().manual_seed(size)  # bench/planner.py's greedy_play_states(100, size, seed=size)
    states = sample_start_positions(100, size, g)
    stop = torch.randint(30, (100,), generator=g)
    for t in range(30):
        nxt, capture = transition(states, greedy(states, size, g), size, g)
        nxt = torch.where(capture.view(-1, 1, 1), sample_start_positions(100, size, g), nxt)
        states = torch.where((t < stop).view(-1, 1, 1), nxt, states)
    trees = MCTSPolicy(simulator, config).trees_for(100)
    best = float("inf")
    for repeat in range(3):
        start = time.perf_counter()
        uct_search(simulator, states, config, torch.Generator().manual_seed(2 + repeat), trees=trees)
        best = min(best, time.perf_counter() - start)
    import adhoc_torchrl

    print(json.dumps({"ms_per_decision": 1e3 * best / 100, "precision": getattr(config, "precision", "fp32"),
                      "package": str(Path(adhoc_torchrl.__file__).parent)}))


def run_child(tree: Path, size: int) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    out = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--child", str(size)], cwd=tree, env=env,
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("commit", nargs="?", help="the commit to compare with")
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 20])
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--child", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child is not None:
        child(args.child)
        return
    if not args.commit:
        parser.error("name the commit to compare with, e.g. 1f119a7")
    from adhoc_torchrl.machine import machine_line

    print(machine_line(), flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        other = Path(tmp) / "other"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(other), args.commit], check=True,
                       capture_output=True)
        try:
            for size in args.sizes:
                times: dict[str, list[float]] = {"this": [], args.commit: []}
                precision = {}
                for _ in range(args.rounds):
                    for name, tree in ((args.commit, other), ("this", ROOT)):
                        result = run_child(tree, size)
                        if Path(result["package"]) != tree / "adhoc_torchrl":
                            raise SystemExit(f"the child for {name} imported {result['package']}, not {tree}")
                        times[name].append(result["ms_per_decision"])
                        precision[name] = result["precision"]
                this, that = min(times["this"]), min(times[args.commit])
                print(f"N = {size}: learned simulator, batch 100, ms per decision: {args.commit} ({precision[args.commit]}) "
                      f"{that:.1f}, this tree ({precision['this']}) {this:.1f}: {that / this:.2f}x faster "
                      f"(each the fastest of {args.rounds} rounds x 3 searches)", flush=True)
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(other)], check=True)


if __name__ == "__main__":
    main()
