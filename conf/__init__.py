"""Hydra configs of the experiments, packaged as ``adhoc_torchrl.conf`` (see pyproject.toml)."""
