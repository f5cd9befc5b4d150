"""TorchRL losses of the learned models, read straight from replay-buffer batches.

Each runs its model as a ``TensorDictModule`` on the batch (the model reads its
``in_keys`` and writes its ``out_keys``) and compares the output with the
observed targets, whose keys are configurable with ``set_keys``; it returns a
TensorDict of ``"loss_*"`` scalars to be summed and minimised.
"""
from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from tensordict import TensorDict, TensorDictBase
from tensordict.utils import NestedKey
from torchrl.objectives import LossModule

from adhoc_torchrl.learning.features import displacement, displacement_class
from adhoc_torchrl.learning.teammate_model import TeammateModel
from adhoc_torchrl.learning.world_models import CategoricalWorldModel, WorldModel


class TeammateLoss(LossModule):
    """Cross-entropy of the teammates' observed actions under ``TeammateModel``."""

    @dataclass
    class _AcceptedKeys:
        teammate_action: NestedKey = ("next", "teammate_action")

    default_keys = _AcceptedKeys
    out_keys = ["loss_teammate"]

    def __init__(self, teammate_model: TeammateModel):
        super().__init__()
        self.teammate_model = teammate_model

    @property
    def in_keys(self) -> list[NestedKey]:
        return [*self.teammate_model.in_keys, self.tensor_keys.teammate_action]

    def _forward_value_estimator_keys(self, **kwargs) -> None:
        pass

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        logits = self.teammate_model(tensordict).get(self.teammate_model.out_keys[0])  # [n, 3, 4]
        actions = tensordict.get(self.tensor_keys.teammate_action)  # [n, 3]
        return TensorDict(loss_teammate=F.cross_entropy(logits.flatten(0, -2), actions.flatten()))


class _WorldModelLoss(LossModule):
    """Shared part: the keys, and the capture head's BCE on observed next states.

    ``capture_weight`` weighs the rare captures up (BCE ``pos_weight``).
    """

    @dataclass
    class _AcceptedKeys:
        positions: NestedKey = "positions"
        next_positions: NestedKey = ("next", "positions")
        terminated: NestedKey = ("next", "terminated")

    default_keys = _AcceptedKeys

    def __init__(self, world_model: WorldModel | CategoricalWorldModel, capture_weight: float = 1.0):
        super().__init__()
        if not capture_weight > 0:
            raise ValueError(f"capture_weight={capture_weight!r} is invalid: must be > 0")
        self.world_model = world_model
        device = next(world_model.parameters()).device
        self.register_buffer("capture_weight", torch.tensor(float(capture_weight), device=device))

    @property
    def in_keys(self) -> list[NestedKey]:
        keys = self.tensor_keys
        model_keys = [*self.world_model.in_keys, *self.world_model.capture_head.in_keys]
        return list(dict.fromkeys([*model_keys, keys.positions, keys.next_positions, keys.terminated]))

    def _forward_value_estimator_keys(self, **kwargs) -> None:
        pass

    def _capture_loss(self, tensordict: TensorDictBase) -> torch.Tensor:
        head = self.world_model.capture_head
        logits = head(tensordict).get(head.out_keys[0])  # [n]
        target = tensordict.get(self.tensor_keys.terminated).reshape(logits.shape).float()
        return F.binary_cross_entropy_with_logits(logits, target, pos_weight=self.capture_weight)

    def _output(self, tensordict: TensorDictBase) -> torch.Tensor:
        """The world model's trained output on the batch."""
        return self.world_model(tensordict).get(self.world_model.out_keys[0])


class MSEWorldModelLoss(_WorldModelLoss):
    """The thesis's loss: squared error of the predicted displacement, plus capture BCE."""

    out_keys = ["loss_delta", "loss_capture"]

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        predicted = self._output(tensordict)  # [n, 5, 2]
        positions, next_positions = tensordict.get(self.tensor_keys.positions), tensordict.get(self.tensor_keys.next_positions)
        target = displacement(positions, next_positions, self.world_model.size).float()
        return TensorDict(loss_delta=F.mse_loss(predicted, target), loss_capture=self._capture_loss(tensordict))


class CategoricalWorldModelLoss(_WorldModelLoss):
    """Cross-entropy of every entity's observed move, plus capture BCE."""

    out_keys = ["loss_displacement", "loss_capture"]

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        logits = self._output(tensordict)  # [n, 5 entities, 5 classes]
        positions, next_positions = tensordict.get(self.tensor_keys.positions), tensordict.get(self.tensor_keys.next_positions)
        target = displacement_class(positions, next_positions, self.world_model.size)  # [n, 5]
        return TensorDict(
            loss_displacement=F.cross_entropy(logits.flatten(0, -2), target.flatten()),
            loss_capture=self._capture_loss(tensordict),
        )


def make_world_model_loss(world_model: WorldModel | CategoricalWorldModel, capture_weight: float = 1.0) -> LossModule:
    """The loss that trains ``world_model``'s kind."""
    loss = {"mse": MSEWorldModelLoss, "categorical": CategoricalWorldModelLoss}[world_model.kind]
    return loss(world_model, capture_weight)
