import pytest
import torch

from adhoc_torchrl.buffer import rollout_transitions
from adhoc_torchrl.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from adhoc_torchrl.learner import LearnerConfig, OnlineLearner, random_play
from adhoc_torchrl.models import TeammateModel, WorldModel


@pytest.fixture(scope="module")
def trained():
    episodes = random_play("greedy", 5, 2, seed=9, max_steps=40)
    learner = OnlineLearner(5, LearnerConfig(world_model="categorical"), seed=0)
    learner.observe(episodes[0])
    return learner, rollout_transitions(episodes[1])


def predictions(learner, data, seed=0):
    positions, joint = data["positions"], data["joint_action"]
    generator = torch.Generator().manual_seed(seed)
    return (
        learner.teammate_model.action_probs(positions),
        *learner.world_model.sample_next(positions, joint, generator),
        learner.world_model.capture_head.logits(positions),
    )


def test_round_trip_gives_identical_predictions(trained, tmp_path):
    learner, data = trained
    learner.save(tmp_path / "models.pt")
    fresh = OnlineLearner(5, LearnerConfig(world_model="categorical"), seed=123)
    fresh.load(tmp_path / "models.pt")
    for before, after in zip(predictions(learner, data), predictions(fresh, data)):
        assert torch.equal(before, after)
    assert fresh.episodes == 1
    saved, loaded = learner.optimizer.state_dict()["state"], fresh.optimizer.state_dict()["state"]
    assert all(torch.equal(saved[k]["exp_avg"], loaded[k]["exp_avg"]) for k in saved)


def test_wrong_world_size(trained, tmp_path):
    trained[0].save(tmp_path / "models.pt")
    with pytest.raises(CheckpointError, match="teammate_model is for world size 5, the model is for size 10"):
        OnlineLearner(10, LearnerConfig(world_model="categorical")).load(tmp_path / "models.pt")


def test_wrong_kind(trained, tmp_path):
    trained[0].save(tmp_path / "models.pt")
    with pytest.raises(CheckpointError, match="is a 'categorical' model, expected 'mse'"):
        OnlineLearner(5, LearnerConfig(world_model="mse")).load(tmp_path / "models.pt")


def test_wrong_shapes(tmp_path):
    save_checkpoint(tmp_path / "small.pt", {"teammate_model": TeammateModel(5, hidden=32)})
    with pytest.raises(CheckpointError, match=r"teammate_model\.net\.0\.weight has shape \[32, 8\], the model expects \[128, 8\]"):
        load_checkpoint(tmp_path / "small.pt", {"teammate_model": TeammateModel(5)})


def test_missing_model_and_optimiser(tmp_path):
    save_checkpoint(tmp_path / "one.pt", {"teammate_model": TeammateModel(5)})
    with pytest.raises(CheckpointError, match="holds no model 'world_model'"):
        load_checkpoint(tmp_path / "one.pt", {"world_model": WorldModel(5)})
    model = TeammateModel(5)
    with pytest.raises(CheckpointError, match="holds no optimiser state"):
        load_checkpoint(tmp_path / "one.pt", {"teammate_model": model}, torch.optim.Adam(model.parameters()))


def test_truncated_missing_and_foreign_files(trained, tmp_path):
    path = tmp_path / "models.pt"
    trained[0].save(path)
    path.write_bytes(path.read_bytes()[:500])
    with pytest.raises(CheckpointError, match="is corrupt or truncated") as info:
        trained[0].load(path)
    assert "\n" not in str(info.value)
    with pytest.raises(CheckpointError, match="does not exist"):
        trained[0].load(tmp_path / "nothing.pt")
    torch.save({"weights": torch.zeros(3)}, tmp_path / "other.pt")
    with pytest.raises(CheckpointError, match="is not an adhoc_torchrl.models checkpoint"):
        trained[0].load(tmp_path / "other.pt")


def test_a_failed_load_changes_nothing(trained, tmp_path):
    save_checkpoint(tmp_path / "one.pt", {"teammate_model": TeammateModel(5, hidden=128), "world_model": WorldModel(6)})
    learner, data = trained
    before = learner.teammate_model.action_probs(data["positions"])
    with pytest.raises(CheckpointError):
        load_checkpoint(tmp_path / "one.pt", {"teammate_model": learner.teammate_model, "world_model": WorldModel(5)})
    assert torch.equal(learner.teammate_model.action_probs(data["positions"]), before)
