"""The experiment protocol (thesis §5.3): the ad hoc agent plays training episodes
with its team, learns after each, and is evaluated after the checkpoint episodes
on the fixed evaluation start states.

Every episode ends with an atomic checkpoint of everything that moves (models,
optimisers, replay buffer, every random stream, the episode counter), so an
interrupted run resumed from its directory finishes with the numbers an
uninterrupted one gives.
"""
from __future__ import annotations

import hashlib
import sys
import time
from pathlib import Path
from typing import Any, Callable

import torch
from omegaconf import DictConfig, OmegaConf
from torchrl.record.loggers.tensorboard import TensorboardLogger
from tqdm import tqdm

from adhoc_torchrl.agents.base import Agent, PlannedModels
from adhoc_torchrl.agents.registry import make_agent
from adhoc_torchrl.envs.adhoc_env import AdHocEnv
from adhoc_torchrl.experiment.checkpoint import (
    CHECKPOINT, PROGRESS, RESULTS, RUN_FORMAT, UNFINISHED_EVALUATION, evaluated, flat_config, load_run_checkpoint, raise_pending, reraise_interrupt, save_atomic, sigterm_as_interrupt,
    write_json_atomic,
)
from adhoc_torchrl.experiment.evaluation import Score, Unfinished, evaluation_start_states, play_episodes, summarize
from adhoc_torchrl.experiment.schedule import schedule, team_at
from adhoc_torchrl.experiment.truth import PlayedTransitions, measure, truth_stream
from adhoc_torchrl.learning.precision import resolved_precision
from adhoc_torchrl.machine import machine_record, torch_threads
from adhoc_torchrl.seeding import evaluation_seed, stream_seed


def make_env(cfg: DictConfig, batch_size: int) -> AdHocEnv:
    """The world with the team of the first training episode."""
    return AdHocEnv(
        *team_at(cfg, 1),
        size=cfg.world.size,
        batch_size=batch_size,
        max_steps=cfg.world.max_steps,
        prey_can_stay=cfg.world.prey_can_stay,
        device=cfg.device,
        seed=stream_seed(cfg.seed, "env"),
    )


SNAPSHOT_SECONDS = 60.0
PROGRESS_SECONDS = 10.0  # how often an evaluation under way updates progress.json


class Experiment:
    """One run: ``cfg`` played out in ``run_dir``.

    An evaluation in progress is saved every ``snapshot_seconds`` (the worlds, the
    ended episodes, the random streams), so an interrupted one resumes where it stood.
    It changes no global torch state: the thread count is the entry point's (``run``).
    """

    def __init__(self, cfg: DictConfig, run_dir: Path, progress: bool | None = None,
                 snapshot_seconds: float = SNAPSHOT_SECONDS):
        self.cfg = cfg
        self.snapshot_seconds = snapshot_seconds
        self.run_dir = run_dir
        self.config = OmegaConf.to_container(cfg, resolve=True)
        self.progress = sys.stderr.isatty() if progress is None else progress
        self.env = make_env(cfg, 1)
        self.agent: Agent = make_agent(cfg, self.env)
        self.eval_env = make_env(cfg, cfg.eval.episodes)
        self.starts = evaluation_start_states(cfg.eval.episodes, cfg.world.size, cfg.eval.seed)
        self.schedule = schedule(cfg.train.evaluate_after)
        self.episodes = self.schedule[-1] if self.agent.learns else 0
        self.episode = 0
        self.evaluations: list[dict] = []
        # seconds of the training episodes played since the last checkpoint; None where a
        # resumed run's checkpoint did not keep them
        self.training_seconds: float | None = 0.0
        self.logger: TensorboardLogger | None = None

    # -- checkpoints -------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        return {
            "format": RUN_FORMAT,
            "config": self.config,
            "episode": self.episode,
            "evaluations": self.evaluations,
            "training_seconds": self.training_seconds,
            "agent": self.agent.state_dict(),
            "env_rng": self.env.rng.get_state(),
        }

    def resume(self, path: Path) -> None:
        state = load_run_checkpoint(path, self.config)
        self.agent.load_state_dict(state["agent"])
        self.env.rng.set_state(state["env_rng"])
        self.episode = int(state["episode"])
        self.evaluations = list(state["evaluations"])
        self.training_seconds = state.get("training_seconds")

    # -- the protocol ------------------------------------------------------------
    def evaluate(self, after_episodes: int) -> dict:
        """Score the agent on the evaluation start states, carrying on from this
        checkpoint's unfinished evaluation if the run directory holds one; with the
        learned models it plans with measured against the true ones on the states it
        played (``truth``, where it has such models and ``eval.truth_states`` is above 0)."""
        for env in (self.env, self.eval_env):  # the team of that moment (a planner over the true team reads self.env's)
            env.set_team(*team_at(self.cfg, max(after_episodes, 1)))
        models = self.agent.planned_models()
        played = PlayedTransitions() if models and self.cfg.eval.truth_states > 0 else None
        path = self.run_dir / UNFINISHED_EVALUATION
        saved = None
        if path.exists():
            try:
                saved = torch.load(path, weights_only=False)
            except Exception as error:  # only a snapshot: the evaluation starts over
                reraise_interrupt(error)
                print(f"warning: {path} is unreadable ({type(error).__name__}); the evaluation starts over", file=sys.stderr)
        if saved is not None and saved.get("after_episodes") == after_episodes:
            resume, earlier = Unfinished(**saved["unfinished"]), saved["seconds"]
            # a snapshot without the pairs played so far (the metric was off) leaves this checkpoint unmeasured
            played = PlayedTransitions(saved["played"]) if played is not None and "played" in saved else None
            self.eval_env.rng.set_state(saved["env_rng"])
            self.agent.set_random_state(saved["agent_rng"])
        else:
            resume, earlier = None, 0.0
            self.eval_env.set_seed(evaluation_seed(self.cfg.seed, after_episodes))
        began = last_saved = last_told = time.perf_counter()
        bar = tqdm(total=self.cfg.world.max_steps, disable=not self.progress, desc=f"evaluation after {after_episodes}",
                   unit="step", leave=False)

        def advance(ended: int) -> None:
            bar.update(1)
            bar.set_postfix(episodes=f"{ended}/{self.cfg.eval.episodes} ended", refresh=False)

        def keep(unfinished: Unfinished) -> None:
            nonlocal last_saved, last_told
            raise_pending()
            if time.perf_counter() - last_told >= PROGRESS_SECONDS:
                self._progress({"after_episodes": after_episodes, "step": int(unfinished.step_count.max()),
                                "max_steps": self.cfg.world.max_steps, "episodes": self.cfg.eval.episodes,
                                "ended": int((~unfinished.running).sum())})
                last_told = time.perf_counter()
            if time.perf_counter() - last_saved >= self.snapshot_seconds:
                save_atomic(path, {
                    "after_episodes": after_episodes, "unfinished": unfinished.state_dict(),
                    "seconds": earlier + time.perf_counter() - began,
                    "env_rng": self.eval_env.rng.get_state(), "agent_rng": self.agent.random_state(),
                    **({} if played is None else {"played": played.state_dict()}),
                })
                last_saved = time.perf_counter()

        steps = play_episodes(self.eval_env, self.agent.policy, self.starts, advance, resume, keep, played)
        bar.close()
        seconds = earlier + time.perf_counter() - began
        score = summarize(steps, self.cfg.world.max_steps, self.cfg.eval.confidence)
        truth = None if played is None else self.against_truth(after_episodes, models, played)
        if self.logger is not None:
            scores = {f"eval/{name}": getattr(score, name) for name in ("mean", "low", "high", "capped")}
            times = {"time/eval_seconds": seconds, "time/eval_ms_per_step": 1e3 * seconds / max(int(steps.max()), 1)}
            if truth is not None:
                scores |= {f"truth/{name}": value for name, value in truth.items() if name != "seconds"}
                times["time/truth_seconds"] = truth["seconds"]
            self.logger.log_metrics(scores | times, after_episodes)
        return {"after_episodes": after_episodes, "team": self.eval_env.team_name, **score.as_dict(), "seconds": seconds,
                "steps": steps.tolist(), **({} if truth is None else {"truth": truth})}

    def against_truth(self, after_episodes: int, models: PlannedModels, played: PlayedTransitions) -> dict[str, float]:
        """``models`` against the true team of the moment and the true rules on the pairs
        ``played`` (``truth.measure``), on the checkpoint's own stream, with its seconds."""
        began = time.perf_counter()
        env, settings = self.eval_env, self.cfg.eval
        scores = measure(models, played, env.current_team, env.size, env.prey_can_stay, states=settings.truth_states,
                         team_draws=settings.truth_team_draws, world_samples=settings.truth_world_samples,
                         generator=truth_stream(self.cfg.seed, after_episodes, env.device))
        return {**scores, "seconds": time.perf_counter() - began}

    def train_episode(self) -> dict[str, float]:
        """Play training episode ``self.episode + 1`` with that episode's team, then learn."""
        began = time.perf_counter()
        self.env.set_team(*team_at(self.cfg, self.episode + 1))
        rollout = self.env.rollout(self.cfg.world.max_steps, self.agent.explore, break_when_any_done=True)
        metrics = self.agent.learn(rollout)
        metrics["train/steps"] = float(rollout.shape[-1])
        metrics["train/captured"] = float(rollout["next", "terminated"].any())
        metrics["time/episode_seconds"] = time.perf_counter() - began
        return metrics

    def results(self) -> dict:
        return {
            "agent": self.cfg.agent.name,
            "team": "_then_".join(str(name) for name, _ in self.cfg.train.team_schedule) or self.cfg.team.name,
            "world": self.cfg.world.size,
            "seed": self.cfg.seed,
            "learns": self.agent.learns,
            "trained_episodes": self.episode,
            "start_states_sha1": hashlib.sha1(self.starts.numpy().tobytes()).hexdigest(),
            "planner_precision": resolved_precision(self.cfg.planner.precision, self.cfg.device),
            "machine": machine_record(self.cfg.device),
            "config": self.config,
            "evaluations": self.evaluations,
        }

    def _checkpoint(self) -> None:
        """Save the run and say how far it is; an unfinished evaluation's snapshot goes
        once its evaluation is in."""
        raise_pending()
        save_atomic(self.run_dir / CHECKPOINT, self.state_dict())
        self._progress()
        unfinished = self.run_dir / UNFINISHED_EVALUATION
        if unfinished.exists():
            unfinished.unlink()

    def _progress(self, evaluating: dict | None = None) -> None:
        """``progress.json``, for whoever watches the run: episodes trained, checkpoints
        evaluated, and how far the evaluation under way is."""
        write_json_atomic(self.run_dir / PROGRESS, {
            "episode": self.episode, "episodes": self.episodes, "evaluated": evaluated(self.evaluations),
            "schedule": self.schedule, "complete": self.complete(), "evaluating": evaluating,
        })

    def complete(self) -> bool:
        """Whether every checkpoint of the schedule has been evaluated."""
        return evaluated(self.evaluations) == self.schedule

    def run(self, announce: Callable[[str], None] | None = None) -> dict:
        """Train and evaluate to the end of the schedule, resuming from the run
        directory's checkpoint; a complete run is left as it is. ``announce`` is
        handed each new evaluation as soon as it is scored, as a line (``describe``)."""
        self.run_dir.mkdir(parents=True, exist_ok=True)
        checkpoint = self.run_dir / CHECKPOINT
        resumed = checkpoint.exists()
        if resumed:
            self.resume(checkpoint)
            if self.complete():
                return self.results()
            if announce:
                announce(f"resuming from its checkpoint after training episode {self.episode} of {self.episodes}")
            self._progress()  # a failure an earlier attempt marked there is over
        if self.cfg.logger.tensorboard:
            # a resumed run hides whatever the interrupted one logged after its checkpoint
            self.logger = ResumableTensorboardLogger(self.run_dir, purge_step=self.episode + 1 if resumed else 0)
        with sigterm_as_interrupt():
            bar = tqdm(total=self.episodes, initial=self.episode, disable=not self.progress, desc="training", unit="ep")
            for after in self.schedule:
                if after in evaluated(self.evaluations):
                    continue
                while self.episode < min(after, self.episodes):  # an agent that learns nothing trains nothing
                    self._train(bar)
                # the checkpoint before an evaluation holds the trained agent, so an
                # interrupted evaluation resumes from it and its own snapshot
                self._score_checkpoint(after, announce)
            bar.close()
        results = self.results()
        write_json_atomic(self.run_dir / RESULTS, results)
        if self.logger is not None:
            final = {f"final/mean_after_{e['after_episodes']}": e["mean"] for e in self.evaluations}
            self.logger.experiment.add_hparams(flat_config(self.config), final, run_name=".")
            self.logger.experiment.flush()
        return results

    def _train(self, bar: tqdm) -> None:
        """One training episode, logged and checkpointed."""
        metrics = self.train_episode()
        self.episode += 1
        if self.training_seconds is not None:
            self.training_seconds += metrics["time/episode_seconds"]
        if self.logger is not None:
            self.logger.log_metrics(metrics, self.episode)
        self._checkpoint()
        bar.update(1)
        bar.set_postfix(steps=int(metrics["train/steps"]))

    def describe(self, evaluation: dict) -> str:
        """An evaluation in one line: who played with whom on which world, when, and its score."""
        after, size = evaluation["after_episodes"], self.cfg.world.size
        when = f"after {after} training episode{'' if after == 1 else 's'}" if self.agent.learns else "(learns nothing)"
        return f"{self.cfg.agent.name} with {evaluation['team']} on {size}x{size} {when}: {Score.of(evaluation)}"

    def _score_checkpoint(self, after: int, announce: Callable[[str], None] | None) -> None:
        """The evaluation of checkpoint ``after``, recorded with the seconds of training
        since the previous checkpoint (``training_seconds``), checkpointed and announced.

        An agent that learns nothing, with no team schedule, plays the same at every
        checkpoint: one evaluation (after 0 episodes) stands for them all."""
        stands_for_all = not self.agent.learns and not self.cfg.train.team_schedule
        trained = {"training_seconds": self.training_seconds}
        if stands_for_all and self.evaluations:
            self.evaluations.append({**self.evaluations[0], "after_episodes": after, **trained})
        else:
            self.evaluations.append({**self.evaluate(0 if stands_for_all else after), "after_episodes": after, **trained})
            if announce is not None:
                announce(self.describe(self.evaluations[-1]))
        self.training_seconds = 0.0
        write_json_atomic(self.run_dir / RESULTS, self.results())
        self._checkpoint()


class ResumableTensorboardLogger(TensorboardLogger):
    """TorchRL's TensorBoard logger whose writer starts with ``purge_step``: TensorBoard
    then drops the events an interrupted run wrote at or after that step, so a resumed
    run has exactly one point per tag and step."""

    def __init__(self, run_dir: Path, purge_step: int):
        self.purge_step = purge_step
        super().__init__(exp_name="tensorboard", log_dir=str(run_dir))

    def _create_experiment(self):
        from torch.utils.tensorboard import SummaryWriter

        return SummaryWriter(log_dir=str(Path(self.log_dir) / self.exp_name), purge_step=self.purge_step)


def run(cfg: DictConfig, run_dir: Path, progress: bool | None = None, announce: Callable[[str], None] | None = None,
        snapshot_seconds: float = SNAPSHOT_SECONDS) -> dict:
    """The run of ``cfg`` in ``run_dir`` (``Experiment.run``), on ``cfg.threads`` torch threads."""
    torch.set_num_threads(torch_threads(cfg.threads))
    return Experiment(cfg, run_dir, progress, snapshot_seconds).run(announce)
