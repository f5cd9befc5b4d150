"""The capture head learns the task's terminal test from observed transitions.

Labels come from ``reference.is_capture`` (docs/world.md written out in plain
Python), so the expectation shares no code with the package. The head is scored
on held-out episodes and on states built next to a capture (three sides held,
the fourth predator elsewhere), against an input-blind control: the same head
trained on the same states with their labels shuffled.
"""
from __future__ import annotations

import random

import pytest
import torch

from adhoc_torchrl.testing import reference as ref
from adhoc_torchrl.learning.buffer import rollout_transitions
from adhoc_torchrl.learning.learner import LearnerConfig, OnlineLearner
from adhoc_torchrl.testing.play import random_play

SIZE = 5


def true_captures(positions: torch.Tensor) -> torch.Tensor:
    return torch.tensor([ref.is_capture([tuple(cell) for cell in state], SIZE) for state in positions.tolist()])


def near_capture_states(count: int, seed: int) -> torch.Tensor:
    """Half captures, half three-sided: the prey's fourth neighbour is empty and the
    fourth predator stands anywhere else. Predators in random slots."""
    rng = random.Random(seed)
    states = []
    for index in range(count):
        prey = (rng.randrange(SIZE), rng.randrange(SIZE))
        around = ref.prey_cells([prey], SIZE)
        if index % 2 == 0:
            predators = list(around)
        else:
            gap = around.pop(rng.randrange(4))
            others = [(x, y) for x in range(SIZE) for y in range(SIZE) if (x, y) not in (prey, gap, *around)]
            predators = [*around, rng.choice(others)]
        rng.shuffle(predators)
        states.append([prey, *predators])
    return torch.tensor(states)


def recall_precision(verdict: torch.Tensor, truth: torch.Tensor) -> tuple[float, float]:
    hits = (verdict & truth).sum().item()
    return hits / max(truth.sum().item(), 1), hits / max(verdict.sum().item(), 1)


def trained_head(data, kind: str, seed: int):
    learner = OnlineLearner(SIZE, LearnerConfig(world_model=kind, epochs=3), seed=seed)
    learner.learn(data)
    return learner.world_model.capture_head


@pytest.mark.parametrize("kind", ["mse", "categorical"])
def test_capture_head_beats_an_input_blind_head_on_held_out_states(kind):
    train = rollout_transitions(random_play("greedy", SIZE, 200, seed=10, max_steps=60))
    held = rollout_transitions(random_play("greedy", SIZE, 200, seed=100, max_steps=60))
    held_truth = true_captures(held["next", "positions"])
    assert torch.equal(held_truth, held["next", "terminated"].reshape(-1))
    near = near_capture_states(1000, seed=0)
    near_truth = true_captures(near)
    assert near_truth.sum() == 500
    base_rate = held_truth.float().mean().item()
    assert 0.01 < base_rate < 0.05 and train["next", "terminated"].sum() > 100  # about 2%, about 150 captures

    head = trained_head(train, kind, seed=0)
    shuffled = train.clone()
    order = torch.randperm(len(train), generator=torch.Generator().manual_seed(0))
    shuffled.set(("next", "terminated"), train["next", "terminated"][order])
    blind = trained_head(shuffled, kind, seed=0)

    # Measured with play seeds 10-14 / 100-104 and learner seeds 0-4, both world
    # models: recall and precision 1.0 on the held-out episodes and on the
    # near-capture states; the head trained on shuffled labels 0.0 and 0.0 on both
    # (a constant head at the base rate would score about 0.02 precision). A head
    # that counted three sides as a capture would score 0.5 precision on ``near``.
    for positions, truth in ((held["next", "positions"], held_truth), (near, near_truth)):
        recall, precision = recall_precision(head.captured(positions), truth)
        assert recall > 0.95 and precision > 0.95, (recall, precision)
        blind_recall, blind_precision = recall_precision(blind.captured(positions), truth)
        assert min(blind_recall, blind_precision) < 0.5, (blind_recall, blind_precision)
