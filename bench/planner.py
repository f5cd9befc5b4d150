"""How fast is a UCT decision?

For N = 5, 10, 20 and for the true simulator (``plastic``: the rules and the
greedy team) and the learned one (``mcts``: a categorical world model and a
teammate model, trained for 10 epochs on 200 random-play episodes of up to
100 steps, seeded), on 100 non-terminal states from all-greedy play:

- ``oracle``: the sequential UCT of the tests (Python tree, batch-1 simulator
  calls), ms per decision, on the first ``--oracle-states`` of the 100;
- ``b1``: one state at a time, as ``MCTSPolicy`` searches it (root parallelism);
- ``b100/1``: 100 states in one search, one tree each, amortised per decision;
- ``b100``: 100 states as ``MCTSPolicy`` searches them (``parallel_batch // 100``
  trees each), amortised, the fastest of 3 searches (the figure set against the floor);
- the learned simulator (``--world-model``: categorical by default, or mse) as
  ``learned fp32 torch`` (the networks as trained, ``planner.precision=fp32``, every
  step in torch ops: the reference and the GPU path), ``learned fp32 fused`` (the
  same with the compiled step of ``planning/fused_step.py``, the CPU default) and,
  where this CPU computes bf16 natively, ``learned bf16 fused`` (the planner's
  bfloat16 copies, ``planner.precision=bf16``); same models, same states;
- the fused step's first call, in a fresh process with an empty numba cache
  (what compiling costs once per machine and version) and in this one (a load
  from the cache), timed apart from every row;
- ``floor``: the simulated steps of the ``b100`` search, timed at the most
  efficient batch size as the learned models' fp32 forward passes alone
  (teammate, world and capture networks with their input features, no
  sampling) for the learned simulator, as bare simulator calls for the true one;
- ``agree``: how often a configuration picks the same root action as an
  independent one-tree search, next to how often two one-tree searches with
  different seeds agree (the noise level): decision quality of root parallelism.

    PYTHONPATH=. python bench/planner.py [--quick]
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

import torch

from adhoc_torchrl.envs.rules import sample_start_positions, transition
from adhoc_torchrl.envs.teams import greedy
from adhoc_torchrl.learning.learner import LearnerConfig, OnlineLearner
from adhoc_torchrl.learning.precision import planner_models
from adhoc_torchrl.machine import machine_line, native_bf16
from adhoc_torchrl.planning.policy import MCTSPolicy, PlannerConfig
from adhoc_torchrl.planning.search import uct_search
from adhoc_torchrl.planning.simulators import Counted, learned_simulator, plastic_simulator
from adhoc_torchrl.learning.teammate_model import TeammateModel
from adhoc_torchrl.learning.world_models import make_world_model
from adhoc_torchrl.planning.types import SearchConfig
from adhoc_torchrl.testing.play import random_play
from adhoc_torchrl.testing.sequential_uct import sequential_uct


def greedy_play_states(count: int, size: int, seed: int) -> torch.Tensor:
    """States where all-greedy play asks for a decision: each world plays 0..29 steps,
    a captured episode starting over from a fresh start (a terminal state is never
    searched)."""
    g = torch.Generator().manual_seed(seed)
    positions = sample_start_positions(count, size, g)
    stop = torch.randint(30, (count,), generator=g)
    for t in range(30):
        nxt, capture = transition(positions, greedy(positions, size, g), size, g)
        nxt = torch.where(capture.view(-1, 1, 1), sample_start_positions(count, size, g), nxt)
        positions = torch.where((t < stop).view(-1, 1, 1), nxt, positions)
    return positions


def seconds(fn, repeat: int = 1) -> float:
    """The fastest of ``repeat`` calls of ``fn``: on a shared machine the others are
    slowed by other work (and the first by oneDNN building kernels for new shapes)."""
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        if torch.cuda.is_initialized():  # a GPU's work is timed to its end, not to its launch
            torch.cuda.synchronize()
        best = min(best, time.perf_counter() - start)
    return best


def per_state_floor(simulator, size: int, device: torch.device, models=None, batches=(256, 1024, 4096, 16384)) -> float:
    """Seconds per simulated state at the most efficient batch size: the forward
    passes of ``models`` (world, teammate) where given, else the simulator's step."""
    g = torch.Generator(device).manual_seed(0)
    best = float("inf")
    for batch in batches:
        states = greedy_play_states(batch, size, 1).to(device)
        joint = torch.randint(simulator.num_actions, (batch, 4), generator=g, device=device)
        if models is None:
            step = lambda: simulator.step(states, joint[:, 0], g)  # noqa: E731
        else:
            world, teammates = models
            step = lambda: (teammates.logits(states), world.raw_output(states, joint),  # noqa: E731
                            world.capture_head.logits(states))
        with torch.no_grad():
            step()  # warm-up
            best = min(best, seconds(step, repeat=5) / batch)
    return best


def learned(size: int, world_model: str, device: torch.device):
    """The ``mcts`` agent's simulator on ``device``: on the CPU fp32 through torch ops and
    fused, and bf16 fused where bf16 is native; on a GPU (where the step is torch's) fp32,
    and bf16 where native. Its models are fitted on the CPU (10 epochs over 200 random-play
    episodes of up to 100 steps, about the protocol's data) so that their capture head fires
    and their outcomes spread like a trained agent's, not like noise."""
    learner = OnlineLearner(size, LearnerConfig(world_model=world_model, epochs=10), seed=0)
    learner.observe(random_play("greedy", size, episodes=200, seed=0, max_steps=100))
    models = (learner.world_model.to(device), learner.teammate_model.to(device))
    if device.type != "cpu":
        rows = [("learned fp32", learned_simulator(*models), models)]
        low = "learned bf16"
    else:
        rows = [("learned fp32 torch", learned_simulator(*models, fused=False), models),
                ("learned fp32 fused", learned_simulator(*models), models)]
        low = "learned bf16 fused"
    if native_bf16(device):
        rows.append((low, learned_simulator(*planner_models("bf16", *models)), models))
    return rows


def first_step_seconds(world_model: str) -> float:
    """Seconds of the fused learned simulator's first step (8 states, N = 5): its
    kernels compiled, or loaded from numba's cache where this process finds them."""
    simulator = learned_simulator(make_world_model(world_model, 5), TeammateModel(5))
    states = greedy_play_states(8, 5, 0)
    start = time.perf_counter()
    simulator.step(states, torch.zeros(8, dtype=torch.long), torch.Generator().manual_seed(0))
    return time.perf_counter() - start


def cold_first_step_seconds(world_model: str) -> float:
    """``first_step_seconds`` in a fresh process with an empty numba cache: the compile."""
    code = f"from bench.planner import first_step_seconds; print(first_step_seconds({world_model!r}))"
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache, "PYTHONPATH": os.pathsep.join(sys.path)}
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    return float(out.stdout.split()[-1])


def bench(name: str, simulator, models, size: int, states: torch.Tensor, config: SearchConfig, args) -> dict:
    batch = states.shape[0]
    policy = MCTSPolicy(simulator, config)
    trees_b100, trees_b1 = policy.trees_for(batch), policy.trees_for(1)
    g = lambda seed: torch.Generator(states.device).manual_seed(seed)  # noqa: E731
    row = dict(N=size, sim=name)

    og = g(9)
    row["oracle"] = 1e3 * seconds(
        lambda: [sequential_uct(simulator, s, config.playouts, config.depth, config.c, config.width, og)
                 for s in states[: args.oracle_states]]
    ) / args.oracle_states if args.oracle_states else float("nan")
    row["b1"] = 1e3 * seconds(
        lambda: [uct_search(simulator, s[None], config, g(3), trees=trees_b1) for s in states[: args.b1_states]]
    ) / args.b1_states

    one_tree = {}
    row["b100/1"] = 1e3 * seconds(lambda: one_tree.setdefault("a", uct_search(simulator, states, config, g(1)))) / batch
    counted = Counted(simulator)
    policy_result = uct_search(counted, states, config, g(2), trees=trees_b100)  # also counts its steps
    row["b100"] = 1e3 * seconds(lambda: uct_search(simulator, states, config, g(2), trees=trees_b100), repeat=3) / batch
    row["floor"] = 1e3 * counted.steps * per_state_floor(simulator, size, states.device, models) / batch

    reference = uct_search(simulator, states, config, g(4)).action
    b1_config = uct_search(simulator, states, config, g(5), trees=trees_b1).action
    agree = lambda result: 100.0 * float((result == reference).double().mean())  # noqa: E731
    row["agree 1-tree"] = agree(one_tree["a"].action)
    row[f"agree b100 ({trees_b100} trees)"] = agree(policy_result.action)
    row[f"agree b1 ({trees_b1} trees)"] = agree(b1_config)
    return row


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true", help="100 playouts, N = 5 and 10: a smoke run")
    parser.add_argument("--sizes", type=int, nargs="+")
    parser.add_argument("--playouts", type=int)
    parser.add_argument("--depth", type=int, default=10)
    parser.add_argument("--oracle-states", type=int, default=6, help="states the sequential oracle times (0: skip it)")
    parser.add_argument("--b1-states", type=int, default=10, help="states timed one at a time")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (training runs use 1)")
    parser.add_argument("--world-model", choices=("categorical", "mse"), default="categorical",
                        help="the learned simulator's world model (learner.world_model)")
    parser.add_argument("--device", default="cpu", help="cpu or cuda[:index]: where the searches run")
    args = parser.parse_args()
    device = torch.device(args.device)
    print(machine_line(device), flush=True)
    torch.set_num_threads(args.threads)
    sizes = args.sizes or ([5, 10] if args.quick else [5, 10, 20])
    config = PlannerConfig(playouts=args.playouts or (100 if args.quick else 1000), depth=args.depth)
    print(f"{config}, torch threads {torch.get_num_threads()}; times in ms per decision", flush=True)
    if device.type == "cpu":
        print(f"fused first step: {cold_first_step_seconds(args.world_model):.2f} s compiling (fresh process, "
              f"empty numba cache), {first_step_seconds(args.world_model):.3f} s in this process (numba's on-disk cache)",
              flush=True)
    print(f"true: the rules and the greedy team; learned: a {args.world_model} world model and a teammate model "
          "(10 epochs on 200 random-play episodes). b1 searches one state as many shallow trees "
          f"(MCTSPolicy's root parallelism: {MCTSPolicy(None, config).trees_for(1)} "
          "trees sharing the playouts); b100 as parallel_batch // 100 trees per state", flush=True)

    header, summary = None, []
    for size in sizes:
        states = greedy_play_states(100, size, seed=size).to(device)
        timed = {}
        for name, simulator, models in [("true", plastic_simulator(greedy, size), None),
                                        *learned(size, args.world_model, device)]:
            row = bench(name, simulator, models, size, states, config, args)
            timed[name] = row
            if header is None:
                header = list(row) + ["oracle/b100", "b100/floor"]
                print(" | ".join(header), flush=True)
            ratios = [row["oracle"] / row["b100"], row["b100"] / row["floor"]]
            cells = [f"{v:.1f}" if isinstance(v, float) else str(v) for v in list(row.values()) + ratios]
            print(" | ".join(cells), flush=True)
        summary.append((size, timed))
    for size, timed in summary:
        learned_rows = {name: row for name, row in timed.items() if name.startswith("learned")}
        line = f"N = {size}: " + ", ".join(f"{name} b100 / fp32 floor = {row['b100'] / row['floor']:.2f}"
                                            for name, row in learned_rows.items())
        if "learned fp32 fused" in timed:
            torch_path, fused = timed["learned fp32 torch"], timed["learned fp32 fused"]
            line += f"; fused speed-up b1 {torch_path['b1'] / fused['b1']:.2f}x, b100 {torch_path['b100'] / fused['b100']:.2f}x"
        print(line, flush=True)


if __name__ == "__main__":
    main()
