"""How well the learned models match held-out transitions (for TensorBoard).

Names are TensorBoard tags: ``teammate/*``, ``world/*``, ``capture/*``.
"""
from __future__ import annotations

import torch
from tensordict import TensorDictBase

from adhoc_torchrl.learning.teammate_model import TeammateModel
from adhoc_torchrl.learning.world_models import CategoricalWorldModel, WorldModel


@torch.no_grad()
def teammate_metrics(teammate_model: TeammateModel, transitions: TensorDictBase) -> dict[str, float]:
    """teammate/accuracy, teammate/log_likelihood on ``transitions`` (buffer layout,
    batch [n]): top-1 hit rate and mean log probability of the teammates' observed
    actions."""
    log_probs = teammate_model.logits(transitions.get("positions")).log_softmax(-1)  # [n, 3, 4]
    actions = transitions.get(("next", "teammate_action"))  # [n, 3]
    return {
        "teammate/accuracy": (log_probs.argmax(-1) == actions).float().mean().item(),
        "teammate/log_likelihood": log_probs.gather(-1, actions.unsqueeze(-1)).mean().item(),
    }


@torch.no_grad()
def world_metrics(world_model: WorldModel | CategoricalWorldModel, transitions: TensorDictBase) -> dict[str, float]:
    """The world model's scores on ``transitions`` (buffer layout, batch [n]).

    - world/predator_exact, world/prey_exact: share of transitions whose
      most likely predicted next cells are exactly right, for all four
      predators / for the prey; world/repaired: share of predictions that
      needed a repair (see the world models).
    - capture/accuracy on the observed next states; capture/recall on the
      captures among them (absent when there are none).
    """
    next_positions = transitions.get(("next", "positions"))
    predicted, repaired = world_model.most_likely_next(transitions.get("positions"), transitions.get("joint_action"))
    exact = (predicted == next_positions).all(-1)  # [n, 5]
    truth = transitions.get(("next", "terminated")).reshape(-1)
    verdict = world_model.capture_head.captured(next_positions)
    metrics = {
        "world/predator_exact": exact[:, 1:].all(-1).float().mean().item(),
        "world/prey_exact": exact[:, 0].float().mean().item(),
        "world/repaired": repaired.float().mean().item(),
        "capture/accuracy": (verdict == truth).float().mean().item(),
    }
    if bool(truth.any()):
        metrics["capture/recall"] = verdict[truth].float().mean().item()
    return metrics
