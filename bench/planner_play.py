"""Do other planner settings (``planner=lean``, ...) play as well as the thesis planner, and for how many simulated steps?

For each agent, team and world, the thesis planner and each planner setting of
``--against`` (``planner=lean`` by default; any overrides, such as
``"planner.rollout=team planner.depth=20"``) play the same evaluation episodes (the
same start states, 100 by default) with the same agent:

- ``plastic`` is built afresh (it learns nothing);
- a learning agent (``--runs DIR``) is loaded from every run directory under DIR
  whose checkpoint holds ``--after`` training episodes (for example the thesis
  table's runs), so both planners search over the same trained models. A run's last
  checkpoint holds the planner's random state as the run's own evaluation left it, so
  the thesis row is another draw of that evaluation, not the run's number (on one
  ``mcts`` checkpoint at 10x10: 26.04 here against the run's 25.54). A setting with
  a learned leaf value (``planner.value_weight`` > 0) on a run that learned none
  learns it first from the run's own episodes in its buffer, one after another, as a
  run learns it.

Printed per planner: mean steps to capture with its 90% t-interval, capped
episodes, simulated steps per decision (every state the search steps, its
rollouts' included) and the evaluation's wall seconds; then the per-episode
difference to the thesis planner with a 90% paired t-interval ("within noise" when it
holds 0, "better" or "worse" when it lies below or above it), the ratio of
simulated steps and the ratios of wall times: of the evaluation and of one
decision over 1 and 100 start states (``--time-batches``). (On a CPU, a search's wall time
follows its sequential playouts more than its simulated steps: the thesis
planner runs its 1000 playouts in up to 125 trees per state, searched side by
side, the lean one its 100 in one tree.)

    PYTHONPATH=. python bench/planner_play.py [--teams greedy aware] [--sizes 10 20] [--runs DIR [--agents mcts]] [--against ...]
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import torch
from omegaconf import OmegaConf
from tensordict import TensorDict

from adhoc_torchrl.experiment.config import compose_config
from adhoc_torchrl.experiment.evaluation import summarize
from adhoc_torchrl.experiment.checkpoint import CHECKPOINT
from adhoc_torchrl.experiment.protocol import Experiment
from adhoc_torchrl.learning.value import episodes_of
from adhoc_torchrl.machine import machine_line, torch_threads
from adhoc_torchrl.planning.simulators import Counted

BASELINE = "planner=thesis"
PLANNING_AGENTS = ("mcts", "mcts_plus", "mcts_true_team", "plastic_nn", "mcts_library")  # those with a learned model to search


def decision_seconds(policy, starts: torch.Tensor, batch: int, repeats: int) -> float:
    """Mean wall seconds of one decision over the first ``batch`` start states, after a warm-up."""
    td = TensorDict(positions=starts[:batch], batch_size=[batch])
    policy(td.clone())
    began = time.perf_counter()
    for _ in range(repeats):
        policy(td.clone())
    return (time.perf_counter() - began) / repeats


def play(overrides: list[str], state: dict | None, timed_batches: list[int], repeats: int) -> dict:
    """One evaluation with ``overrides``, of the agent saved in ``state`` if given: its
    record with ``per_decision``, the simulated steps per decision, and ``decision`` the
    seconds of one decision over each of ``timed_batches`` start states (timed after the
    evaluation, so that its random streams are the untimed run's)."""
    cfg = compose_config(*overrides, "logger.tensorboard=false")
    torch.set_num_threads(torch_threads(cfg.threads))  # as a run: threads that wait on each other stall a shared CPU
    with tempfile.TemporaryDirectory() as run_dir:
        experiment = Experiment(cfg, Path(run_dir), progress=False)
        after = 0
        if state is not None:
            experiment.agent.load_state_dict(with_value(experiment.agent, state["agent"], cfg.learner.capacity))
            after = int(state["episode"])
        policy = experiment.agent.policy
        counted = policy.simulator = Counted(policy.simulator)
        record = experiment.evaluate(after)
        simulated = counted.steps  # the evaluation's alone: the timed decisions below step states too
        batches = sorted({min(b, experiment.starts.shape[0]) for b in timed_batches})
        decision = {b: decision_seconds(policy, experiment.starts, b, repeats) for b in batches}
    return {**record, "per_decision": simulated / max(sum(record["steps"]), 1), "decision": decision}


def with_value(agent, saved: dict, capacity: int) -> dict:
    """``saved`` (an agent's state) with the leaf value an agent of ``planner.value_weight`` > 0
    learns: where its run did not learn one, learned here from the run's own episodes,
    one after another as a run learns it, on its own stream."""
    value = getattr(agent, "value", None)
    if value is None or "value" in saved:
        return saved
    transitions = saved["learner"]["transitions"]
    if transitions.shape[0] >= capacity:
        raise SystemExit(f"the run's buffer is full ({transitions.shape[0]} transitions, learner.capacity={capacity}): "
                         "its first episodes are gone, so its value cannot be learned here")
    for episode in episodes_of(transitions):
        value.learn(episode)
    return {**saved, "value": value.state_dict()}


def trained_agents(
    runs: Path, after: int, agents: list[str], teams: list[str], sizes: list[int]
) -> list[tuple[str, list[str], dict]]:
    """(label, overrides, checkpoint state) of each run of ``agents`` under ``runs`` trained for ``after`` episodes."""
    found = []
    for checkpoint in sorted(runs.rglob(CHECKPOINT)):
        overrides_file = checkpoint.parent / ".hydra" / "overrides.yaml"
        if not overrides_file.exists():
            continue
        state = torch.load(checkpoint, map_location="cpu", weights_only=False)
        config = state["config"]
        if (state["episode"] != after or config["agent"]["name"] not in agents or config["team"]["name"] not in teams
                or config["world"]["size"] not in sizes):
            continue
        kept = [o for o in OmegaConf.load(overrides_file)  # the run's precision stays: both planners compute in it
                if o.startswith("planner.precision") or not o.startswith(("planner", "hydra", "eval.episodes"))]
        found.append((f"{config['agent']['name']} seed {config['seed']}", kept, state))
    return found


def difference(other: list[int], thesis: list[int]) -> str:
    """other - thesis per episode, its 90% paired t-interval and the verdict."""
    score = summarize(torch.tensor(other) - torch.tensor(thesis), max_steps=10**9)
    verdict = "better" if score.high < 0 else "worse" if score.low > 0 else "within noise"
    return f"minus thesis {score.mean:+6.2f} [{score.low:+6.2f}, {score.high:+6.2f}]: {verdict}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--teams", nargs="+", default=["greedy", "aware"])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 20])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--runs", type=Path, help="score the learning agents of these runs' checkpoints, not plastic")
    parser.add_argument("--after", type=int, default=200, help="the training episodes a run's checkpoint must hold")
    parser.add_argument("--agents", nargs="+", default=["mcts"], choices=PLANNING_AGENTS,
                        help="with --runs: the planning agents whose runs are scored")
    parser.add_argument("--against", nargs="+", default=["planner=lean"],
                        help="planner settings to set against the thesis planner, each one string of overrides")
    parser.add_argument("--time-batches", type=int, nargs="*", default=[1, 100],
                        help="also time one decision over this many start states (none: no timing)")
    parser.add_argument("--repeats", type=int, default=3, help="decisions timed per batch")
    args = parser.parse_args()
    print(machine_line(), flush=True)
    if args.runs is None:
        agents = [("plastic", ["agent=plastic", f"team={team}", f"world.size={size}"], None)
                  for team in args.teams for size in args.sizes]
    else:
        agents = trained_agents(args.runs, args.after, args.agents, args.teams, args.sizes)
    for label, overrides, state in agents:
        records = {}
        for planner in [BASELINE, *args.against]:
            record = records[planner] = play([*overrides, *planner.split(), f"eval.episodes={args.episodes}"], state,
                                             args.time_batches, args.repeats)
            timed = "".join(f"  b{b} {1e3 * t:7.0f} ms/decision" for b, t in record["decision"].items())
            print(f"{label} {' '.join(overrides)} {planner}: {record['mean']:6.2f} "
                  f"[{record['low']:6.2f}, {record['high']:6.2f}] capped {record['capped']:3d}  "
                  f"{record['per_decision']:7.0f} steps/decision  evaluation {record['seconds']:6.0f} s{timed}", flush=True)
        thesis = records[BASELINE]
        for planner in args.against:
            record = records[planner]
            times = "".join(f", b{b} decision {record['decision'][b] / thesis['decision'][b]:.2f}x" for b in record["decision"])
            print(f"{label} {' '.join(overrides)} {planner}: {difference(record['steps'], thesis['steps'])}; "
                  f"{thesis['per_decision'] / record['per_decision']:.1f}x fewer simulated steps; wall time against "
                  f"the thesis planner's: evaluation {record['seconds'] / thesis['seconds']:.2f}x{times}", flush=True)


if __name__ == "__main__":
    main()
