"""Run one ad hoc teamwork experiment (or a sweep with -m).

    python train.py agent=handcoded team=greedy world=5
    python train.py -m agent=handcoded,random team=greedy,aware world=5,10,20
"""
from __future__ import annotations

import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig

from adhoc_torchrl.agents.registry import AGENTS
from adhoc_torchrl.experiment.config import ConfigError, check_group_overrides, quote_group_values, validate
from adhoc_torchrl.envs.teams import TEAMS

CONF_DIR = Path(__file__).resolve().parent / "conf"


@hydra.main(config_path="conf", config_name="config", version_base=None)
def main(cfg: DictConfig) -> None:
    try:
        validate(cfg, AGENTS, TEAMS)
    except ConfigError as error:
        sys.exit(f"error: {error}")
    from adhoc_torchrl.experiment.checkpoint import CheckpointError
    from adhoc_torchrl.experiment.protocol import run  # after validation: nothing is built for a bad config

    hydra_cfg = HydraConfig.get()
    run_dir = Path(hydra_cfg.runtime.output_dir)
    quiet = hydra_cfg.mode == RunMode.MULTIRUN or not sys.stderr.isatty()
    try:
        results = run(cfg, run_dir, progress=not quiet)
    except CheckpointError as error:
        sys.exit(f"error: {error}")
    except KeyboardInterrupt:
        sys.exit(f"interrupted: the last complete checkpoint is in {run_dir}; resume with hydra.run.dir={run_dir}")
    evaluations = results["evaluations"] if results["learns"] else results["evaluations"][:1]
    for evaluation in evaluations:
        when = f"after {evaluation['after_episodes']} training episodes" if results["learns"] else "(learns nothing)"
        print(
            f"{cfg.agent.name} with {cfg.team.name} on {cfg.world.size}x{cfg.world.size} {when}: "
            f"{evaluation['mean']:.2f} steps to capture, "
            f"{evaluation['confidence']:.0%} CI [{evaluation['low']:.2f}, {evaluation['high']:.2f}], "
            f"{evaluation['capped']}/{evaluation['episodes']} capped"
        )
    print(f"results: {run_dir / 'results.json'}")


if __name__ == "__main__":
    try:
        check_group_overrides(sys.argv[1:], CONF_DIR)
    except ConfigError as error:
        sys.exit(f"error: {error}")
    sys.argv[1:] = quote_group_values(sys.argv[1:])
    main()
