import pytest
import torch

from adhoc_torchrl.learning.buffer import TRANSITION_KEYS, make_transition_buffer, rollout_transitions
from adhoc_torchrl.testing.play import random_play
from adhoc_torchrl.learning.losses import CategoricalWorldModelLoss, MSEWorldModelLoss, TeammateLoss
from adhoc_torchrl.learning.teammate_model import TeammateModel
from adhoc_torchrl.learning.world_models import CategoricalWorldModel, WorldModel


@pytest.fixture(scope="module")
def rollout():
    return random_play("aware", 5, 6, seed=4, max_steps=60)


def test_only_steps_up_to_each_episode_end_are_kept(rollout):
    done = rollout["next", "done"].squeeze(-1)  # [6, 60]
    lengths = done.float().argmax(-1) + 1
    lengths[~done.any(-1)] = done.shape[-1]
    transitions = rollout_transitions(rollout)
    assert transitions.shape == (int(lengths.sum()),)
    assert int(transitions["next", "done"].sum()) == int(done.any(-1).sum())  # one done per ended episode
    first = rollout[1, : int(lengths[1])]
    start = int(lengths[0])
    assert torch.equal(transitions["positions"][start : start + len(first)], first["positions"])
    assert torch.equal(transitions["joint_action"][:, 0], transitions["action"])
    assert torch.equal(transitions["joint_action"][:, 1:], transitions["next", "teammate_action"])


def test_transitions_round_trip_through_the_buffer(rollout):
    transitions = rollout_transitions(rollout)
    buffer = make_transition_buffer(batch_size=32, generator=torch.Generator().manual_seed(0))
    buffer.extend(transitions)
    stored = buffer[torch.arange(len(transitions))]
    for key in TRANSITION_KEYS:
        assert torch.equal(stored[key], transitions[key]), key


def test_one_iteration_is_one_epoch(rollout):
    transitions = rollout_transitions(rollout)
    buffer = make_transition_buffer(batch_size=32, generator=torch.Generator().manual_seed(0))
    buffer.extend(transitions)
    for _ in range(2):
        seen = torch.cat([batch["index"] for batch in buffer])
        assert torch.equal(seen.sort().values, torch.arange(len(transitions)))


def test_sampled_batches_hold_what_the_losses_read(rollout):
    buffer = make_transition_buffer(batch_size=16, generator=torch.Generator().manual_seed(0))
    buffer.extend(rollout_transitions(rollout))
    batch = buffer.sample()
    losses = [TeammateLoss(TeammateModel(5)), MSEWorldModelLoss(WorldModel(5)), CategoricalWorldModelLoss(CategoricalWorldModel(5))]
    for loss in losses:
        assert set(loss.in_keys) <= set(batch.keys(include_nested=True)), type(loss).__name__
        out = loss(batch)
        assert set(out.keys()) == set(loss.out_keys) and all(torch.isfinite(v) for v in out.values())


def test_sampling_is_seeded(rollout):
    def indices(seed):
        buffer = make_transition_buffer(batch_size=16, generator=torch.Generator().manual_seed(seed))
        buffer.extend(rollout_transitions(rollout))
        return buffer.sample()["index"]

    assert torch.equal(indices(1), indices(1)) and not torch.equal(indices(1), indices(2))


def test_bad_input_is_named(rollout):
    with pytest.raises(KeyError, match="teammate_action"):
        rollout_transitions(rollout.exclude(("next", "teammate_action")))
    with pytest.raises(ValueError, match="capacity=0 is invalid"):
        make_transition_buffer(capacity=0)
