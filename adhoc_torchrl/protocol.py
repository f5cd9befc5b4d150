"""One experiment run: build the env and agent, evaluate on the fixed start states,
log to TensorBoard and write ``results.json`` into the run directory."""
from __future__ import annotations

import hashlib
import json
import os
import time
from pathlib import Path

import torch
from omegaconf import DictConfig, OmegaConf
from torchrl.record.loggers.tensorboard import TensorboardLogger

from adhoc_torchrl.adhoc_env import AdHocEnv
from adhoc_torchrl.agents import make_agent
from adhoc_torchrl.evaluation import Score, evaluation_start_states, play_episodes, summarize


def write_json_atomic(path: Path, payload: dict) -> None:
    """Write to a temporary file, then rename: a reader never sees half a file."""
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(payload, indent=2))
    os.replace(tmp, path)


def flat_hparams(cfg: DictConfig) -> dict[str, float | int | str | bool]:
    """The resolved config as the flat scalar dict TensorBoard's HParams tab takes."""
    flat: dict = {}

    def walk(node, prefix: str) -> None:
        for key, value in node.items():
            name = f"{prefix}{key}"
            if isinstance(value, dict):
                walk(value, f"{name}.")
            else:
                flat[name] = value if isinstance(value, (int, float, str, bool)) else str(value)

    walk(OmegaConf.to_container(cfg, resolve=True), "")
    return flat


def make_env(cfg: DictConfig, batch_size: int) -> AdHocEnv:
    return AdHocEnv(
        cfg.team.name,
        size=cfg.world.size,
        batch_size=batch_size,
        max_steps=cfg.world.max_steps,
        prey_can_stay=cfg.world.prey_can_stay,
        device=cfg.device,
        seed=cfg.seed,
    )


def log_score(logger: TensorboardLogger | None, score: Score, step: int) -> None:
    if logger is None:
        return
    logger.log_scalar("eval/mean_steps", score.mean, step)
    logger.log_scalar("eval/ci_low", score.low, step)
    logger.log_scalar("eval/ci_high", score.high, step)
    logger.log_scalar("eval/capped", score.capped, step)


def run(cfg: DictConfig, run_dir: Path) -> dict:
    """Evaluate ``cfg.agent`` with ``cfg.team`` on ``cfg.eval.episodes`` fixed start states."""
    run_dir.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(cfg.seed)
    env = make_env(cfg, cfg.eval.episodes)
    policy = make_agent(cfg, env)
    starts = evaluation_start_states(cfg.eval.episodes, cfg.world.size, cfg.eval.seed)
    logger = TensorboardLogger(exp_name="tensorboard", log_dir=str(run_dir)) if cfg.logger.tensorboard else None

    began = time.perf_counter()
    steps = play_episodes(env, policy, starts)
    seconds = time.perf_counter() - began
    score = summarize(steps, cfg.world.max_steps, cfg.eval.confidence)
    log_score(logger, score, 0)
    if logger is not None:
        logger.log_scalar("time/eval_seconds", seconds, 0)
        logger.experiment.add_hparams(
            flat_hparams(cfg), {"final/mean_steps": score.mean, "final/capped": score.capped}, run_name="."
        )
        logger.experiment.flush()

    results = {
        "agent": cfg.agent.name,
        "team": cfg.team.name,
        "world": cfg.world.size,
        "seed": cfg.seed,
        "start_states_sha1": hashlib.sha1(starts.numpy().tobytes()).hexdigest(),
        "evaluations": [{"after_episodes": 0, **score.as_dict(), "seconds": seconds, "steps": steps.tolist()}],
    }
    write_json_atomic(run_dir / "results.json", results)
    return results
