"""Where a learning agent's world model departs from the rules, and what each learned part costs in play.

For each run directory given (its ``checkpoint.pt``: a learning agent with a world
model, such as ``mcts`` or ``mcts_plus``):

- **errors**: on states the true team visits (random starts and 12 steps of the team's
  play, 400 starts) with the team's joint action (predator 0's move random), the share of
  each entity whose most likely next cell (``most_likely_next``) no outcome of the rules
  gives with the prey standing still, over all 120 turn orders. For the prey that is any
  predicted move: standing still is what a deterministic model should say, since the
  prey's five moves are equally likely. The predators' errors are also split by whether
  the cell their move aims at is free or taken now. (The world TV of the truth measures
  mixes these with the prey's randomness, which no deterministic model can match.)
- **play** (``--play``): the agent's own evaluation (same start states), then again with
  its teammate model replaced by the true team (``true team``), with its world model
  replaced by the rules (``true world``), and, for an ``mse`` world model, with the prey's
  predicted move set to standing still (``prey still``: what the prey's errors cost); mean
  steps with a 90% t-interval, and each swap's difference to its own play per episode with
  a 90% paired t-interval.
- **a perfect deterministic model** (``--prey-still TEAM:N ...``): ``plastic`` (the rules and
  the true team) with the prey's move in its plans fixed to standing still, against
  ``plastic`` itself, on the evaluation's start states: what the best a deterministic world
  model can say costs in play.

    PYTHONPATH=. python bench/world_model_errors.py [RUN_DIR ...] [--play] [--episodes 100] [--prey-still greedy:5 aware:5]
"""
from __future__ import annotations

import argparse
import copy
import tempfile
from pathlib import Path

import torch
from omegaconf import OmegaConf

from adhoc_torchrl.envs import rules
from adhoc_torchrl.envs.rules import PREY
from adhoc_torchrl.envs.torus import NUM_MOVES, torus_tables
from adhoc_torchrl.experiment.config import compose_config
from adhoc_torchrl.experiment.evaluation import summarize
from adhoc_torchrl.experiment.protocol import Experiment
from adhoc_torchrl.learning.world_models import WorldModel
from adhoc_torchrl.machine import machine_line
from adhoc_torchrl.planning.simulators import PursuitSimulator, true_dynamics, true_teammates
from adhoc_torchrl.testing.play import team_joint_actions

STAY = NUM_MOVES  # the prey's move index for standing still


def loaded(run: Path, episodes: int) -> tuple[Experiment, dict, tempfile.TemporaryDirectory]:
    """The run's experiment with its agent as the checkpoint left it, in a scratch directory."""
    state = torch.load(run / "checkpoint.pt", map_location="cpu", weights_only=False)
    cfg = OmegaConf.create(state["config"])
    cfg.logger.tensorboard, cfg.eval.episodes = False, episodes
    scratch = tempfile.TemporaryDirectory()
    experiment = Experiment(cfg, Path(scratch.name), progress=False)
    experiment.agent.load_state_dict(state["agent"])
    return experiment, state, scratch


def errors(experiment: Experiment) -> None:
    world, size = experiment.agent.planned_models().world, experiment.env.size
    team = experiment.env.current_team
    generator = torch.Generator().manual_seed(1)
    positions, joint = team_joint_actions(team, size, generator, batch=400, steps=12)  # [B, 5, 2], [B, 4]
    batch = positions.shape[0]
    # every outcome, in draw order: the prey's move is the draw modulo its five moves
    outcomes = rules.transition_outcomes(positions, joint, size, prey_can_stay=True)[0][:, STAY :: NUM_MOVES + 1]
    predicted, _ = world.most_likely_next(positions, joint)
    wrong = ~(outcomes == predicted.unsqueeze(1)).all(-1).any(1)  # [B, 5]
    tables = torus_tables(size, positions.device)
    ids = tables.entity_ids(positions)  # [5, B]
    targets = tables.step(ids[1:], joint.t().long())  # [4, B] the cells the predators' moves aim at
    taken = (targets.unsqueeze(0) == ids.unsqueeze(1)).any(0).t()  # [B, 4]
    shares = " ".join(f"{share:.3f}" for share in wrong.float().mean(0).tolist())
    print(f"  errors (prey, predators 0..3): {shares}; any: {wrong.any(-1).float().mean():.3f} of {batch} states")
    for name, where in (("free", ~taken), ("taken", taken)):
        rates = " ".join(f"{wrong[:, 1 + p][where[:, p]].float().mean():.3f}" for p in range(4))
        print(f"  predators 0..3 whose target cell is {name}: {rates} (share {where.float().mean():.2f})")


def prey_still_dynamics(size: int):
    """The rules with the prey standing still, the turn order drawn as the rules draw it."""
    def step(positions: torch.Tensor, joint: torch.Tensor, generator: torch.Generator | None):
        orders = torch.randint(0, 120, (positions.shape[0],), generator=generator, device=positions.device)
        return rules.step_by_draw(positions, joint, STAY + (NUM_MOVES + 1) * orders, size, True)
    return step


def prey_still(team: str, size: int, episodes: int) -> None:
    for label in ("plastic", "prey still"):
        cfg = compose_config("agent=plastic", f"team={team}", f"world={size}", f"eval.episodes={episodes}",
                             "logger.tensorboard=false", "threads=1")
        with tempfile.TemporaryDirectory() as scratch:
            experiment = Experiment(cfg, Path(scratch), progress=False)
            if label == "prey still":
                experiment.agent.policy.simulator = PursuitSimulator(true_teammates(experiment.env.current_team, size),
                                                                     prey_still_dynamics(size))
            record = experiment.evaluate(0)
        score = summarize(torch.tensor(record["steps"]), max_steps=cfg.world.max_steps)
        print(f"{team} {size}x{size}, {label:<10}: {score.mean:.2f} [{score.low:.2f}, {score.high:.2f}]")


def prey_still_world(world: WorldModel):
    """``world.sample_next`` with the prey's predicted displacement set to zero."""
    still = copy.deepcopy(world)
    predicted = still.raw_output

    def raw_output(positions: torch.Tensor, joint_action: torch.Tensor) -> torch.Tensor:
        return predicted(positions, joint_action).index_fill(-2, torch.tensor([PREY]), 0.0)  # [..., 5, 2]

    still.raw_output = raw_output
    return still.sample_next


def play(run: Path, episodes: int) -> None:
    own = None
    for label in ("own", "true team", "true world", "prey still"):
        experiment, state, scratch = loaded(run, episodes)
        with scratch:
            policy, size, team = experiment.agent.policy, experiment.env.size, experiment.env.current_team
            world = experiment.agent.planned_models().world
            if label == "prey still" and not isinstance(world, WorldModel):
                continue
            learned = policy.simulator
            teammates = true_teammates(team, size) if label == "true team" else learned.teammates
            if label == "true world":
                dynamics = true_dynamics(size, experiment.env.prey_can_stay)
            elif label == "prey still":
                dynamics = prey_still_world(world)
            else:
                dynamics = learned.dynamics
            policy.simulator = PursuitSimulator(teammates, dynamics)
            steps = torch.tensor(experiment.evaluate(int(state["episode"]))["steps"])
        score = summarize(steps, max_steps=experiment.cfg.world.max_steps)
        line = f"  play, {label:<10}: {score.mean:.2f} [{score.low:.2f}, {score.high:.2f}]"
        if own is None:
            own = steps
        else:
            paired = summarize(steps - own, max_steps=10**9)
            line += f"; minus own {paired.mean:+.2f} [{paired.low:+.2f}, {paired.high:+.2f}] (paired)"
        print(line, flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="*", type=Path)
    parser.add_argument("--play", action="store_true", help="also play with the true team, then the true world")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--prey-still", nargs="+", default=[], metavar="TEAM:N")
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(machine_line(), "torch threads 1")
    for run in args.runs:
        experiment, state, scratch = loaded(run, args.episodes)
        with scratch:
            cfg = experiment.cfg
            print(f"{run}: {cfg.agent.name} ({cfg.learner.world_model}, {cfg.learner.world_inputs}) with {cfg.team.name} "
                  f"on {cfg.world.size}x{cfg.world.size}, seed {cfg.seed}, after {state['episode']} episodes")
            errors(experiment)
        if args.play:
            play(run, args.episodes)
    for cell in args.prey_still:
        team, size = cell.split(":")
        prey_still(team, int(size), args.episodes)


if __name__ == "__main__":
    main()
