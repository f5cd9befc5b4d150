"""Evaluation: fixed start states, batched episodes, and t-interval summaries."""
from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Callable

import torch
from scipy import stats
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModuleBase

from adhoc_torchrl.envs.pursuit_env import PursuitEnv
from adhoc_torchrl.envs.rules import check_size, sample_start_positions


def evaluation_start_states(count: int, size: int, seed: int) -> torch.Tensor:
    """The evaluation start states: a function of (count, size, seed) alone, so every
    agent, team, run and training seed is scored on the same worlds (paired comparison)."""
    generator = torch.Generator().manual_seed(int(seed))
    return sample_start_positions(count, check_size(size), generator)


@dataclass
class Unfinished:
    """An evaluation part-way: where every world is and which episodes have ended."""

    positions: torch.Tensor  # [E, 5, 2]
    step_count: torch.Tensor  # [E, 1] long
    running: torch.Tensor  # [E] bool
    steps: torch.Tensor  # [E] long, the length of each ended episode (max_steps while running)

    def state_dict(self) -> dict:
        return {name: getattr(self, name).cpu() for name in ("positions", "step_count", "running", "steps")}


def play_episodes(
    env: PursuitEnv,
    policy: TensorDictModuleBase,
    start_positions: torch.Tensor,
    on_step: Callable[[int], None] | None = None,
    resume: Unfinished | None = None,
    on_progress: Callable[[Unfinished], None] | None = None,
    on_transition: Callable[[TensorDictBase], None] | None = None,
) -> torch.Tensor:
    """Play one episode per start state, all at once, until each ends.

    ``env.batch_size`` must equal the number of start states. Returns the steps
    each episode lasted ([E] long); a capped episode lasts ``env.max_steps``.
    Only the worlds still running are handed to the policy (a planner's time goes
    where it counts); finished worlds step on unobserved. ``on_step`` is told
    after every step how many episodes have ended so far (a progress bar);
    ``on_progress`` is handed the evaluation as it stands after every step, and
    ``resume`` carries on from such a state (with the random streams of that
    moment restored by the caller, the episodes end as they would have).
    ``on_transition`` is handed every step's transitions of the worlds the policy acted
    in (the state, ``"action"``, ``("next", ...)``), before ``on_progress``.
    """
    count = start_positions.shape[0]
    if resume is None:
        resume = Unfinished(
            positions=start_positions,
            step_count=torch.zeros((count, 1), dtype=torch.long),
            running=torch.ones(count, dtype=torch.bool),
            steps=torch.full((count,), env.max_steps, dtype=torch.long),
        )
    td = env.reset(
        TensorDict(positions=resume.positions, step_count=resume.step_count, batch_size=[count]).to(env.device),
        set_state=True,
    )
    steps, running = resume.steps.to(env.device).clone(), resume.running.to(env.device).clone()
    action = torch.zeros(env.full_action_spec[env.action_key].shape, dtype=torch.long, device=env.device)
    while running.any():
        action[running] = policy(td[running].exclude("action"))["action"]
        td = env.step(td.set("action", action))
        if on_transition is not None:
            on_transition(td[running])
        ended = running & td["next", "done"].view(-1)
        steps[ended] = td["next", "step_count"].view(-1)[ended]
        running &= ~ended
        td = env.step_mdp(td)
        if on_step is not None:
            on_step(count - int(running.sum()))
        if on_progress is not None:
            on_progress(Unfinished(td["positions"], td["step_count"], running, steps))
    return steps.cpu()


@dataclass
class Score:
    """Mean steps to capture with a two-sided t-interval, and the capped count."""

    mean: float
    low: float
    high: float
    episodes: int
    capped: int
    confidence: float

    def as_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def of(cls, evaluation: dict) -> "Score":
        """The score of an evaluation's record (``Experiment.evaluate``'s dict)."""
        return cls(**{f.name: evaluation[f.name] for f in fields(cls)})

    def __str__(self) -> str:
        interval = "one episode: no interval" if self.episodes < 2 else f"{self.confidence:.0%} CI [{self.low:.2f}, {self.high:.2f}]"
        return f"{self.mean:.2f} steps to capture, {interval}, {self.capped}/{self.episodes} capped"


def summarize(steps: torch.Tensor, max_steps: int, confidence: float = 0.9) -> Score:
    values = steps.double()
    n = values.numel()
    mean = float(values.mean())
    half = 0.0
    if n > 1:
        sem = float(values.std(unbiased=True)) / n**0.5
        half = float(stats.t.ppf(0.5 + confidence / 2, n - 1)) * sem
    return Score(mean, mean - half, mean + half, n, int((steps >= max_steps).sum()), confidence)
