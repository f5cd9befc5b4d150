import json

import pytest
import torch

from adhoc_torchrl.checkpoint import CheckpointError
from adhoc_torchrl.protocol import CHECKPOINT, Experiment, run
from conftest import compose_config


def test_non_learning_agent_is_evaluated_once_for_every_checkpoint(tmp_path):
    cfg = compose_config("agent=handcoded", "world='5'", "eval.episodes=20", "train.evaluate_after=[1,3]")
    results = run(cfg, tmp_path, progress=False)
    assert [e["after_episodes"] for e in results["evaluations"]] == [1, 3]
    assert results["evaluations"][0]["steps"] == results["evaluations"][1]["steps"]
    assert results["trained_episodes"] == 0 and not results["learns"]
    assert json.loads((tmp_path / "results.json").read_text())["evaluations"][0]["mean"] == results["evaluations"][0]["mean"]


def test_corrupt_checkpoint_is_a_clear_error_and_is_kept(tmp_path):
    cfg = compose_config("agent=random", "eval.episodes=5")
    (tmp_path / CHECKPOINT).write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="corrupt or truncated"):
        run(cfg, tmp_path, progress=False)
    assert (tmp_path / CHECKPOINT).read_bytes() == b"not a checkpoint"
    assert not (tmp_path / "results.json").exists()


def test_checkpoint_of_another_config_is_refused(tmp_path):
    first = Experiment(compose_config("agent=random", "eval.episodes=5", "seed=1"), tmp_path)
    torch.save(first.state_dict(), tmp_path / CHECKPOINT)
    with pytest.raises(CheckpointError, match=r"another config: seed=1 there, 2 here"):
        run(compose_config("agent=random", "eval.episodes=5", "seed=2"), tmp_path, progress=False)
