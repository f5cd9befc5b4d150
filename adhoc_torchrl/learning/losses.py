"""TorchRL losses of the learned models, read straight from replay-buffer batches.

Each returns a TensorDict of ``"loss_*"`` scalars to be summed and minimised;
the keys it reads are configurable with ``set_keys`` and listed by ``in_keys``.
"""
from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from tensordict import TensorDict, TensorDictBase
from tensordict.utils import NestedKey
from torchrl.objectives import LossModule

from adhoc_torchrl.learning.features import displacement, displacement_class
from adhoc_torchrl.learning.models import CategoricalWorldModel, TeammateModel, WorldModel


class TeammateLoss(LossModule):
    """Cross-entropy of the teammates' observed actions under ``TeammateModel``."""

    @dataclass
    class _AcceptedKeys:
        positions: NestedKey = "positions"
        teammate_action: NestedKey = ("next", "teammate_action")

    default_keys = _AcceptedKeys
    out_keys = ["loss_teammate"]

    def __init__(self, teammate_model: TeammateModel):
        super().__init__()
        self.teammate_model = teammate_model

    @property
    def in_keys(self) -> list[NestedKey]:
        return [self.tensor_keys.positions, self.tensor_keys.teammate_action]

    def _forward_value_estimator_keys(self, **kwargs) -> None:
        pass

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        logits = self.teammate_model.logits(tensordict.get(self.tensor_keys.positions))  # [n, 3, 4]
        actions = tensordict.get(self.tensor_keys.teammate_action)  # [n, 3]
        return TensorDict(loss_teammate=F.cross_entropy(logits.flatten(0, -2), actions.flatten()))


class _WorldModelLoss(LossModule):
    """Shared part: the keys, and the capture head's BCE on observed next states.

    ``capture_weight`` weighs the rare captures up (BCE ``pos_weight``).
    """

    @dataclass
    class _AcceptedKeys:
        positions: NestedKey = "positions"
        joint_action: NestedKey = "joint_action"
        next_positions: NestedKey = ("next", "positions")
        terminated: NestedKey = ("next", "terminated")

    default_keys = _AcceptedKeys

    def __init__(self, world_model: WorldModel | CategoricalWorldModel, capture_weight: float = 1.0):
        super().__init__()
        if not capture_weight > 0:
            raise ValueError(f"capture_weight={capture_weight!r} is invalid: must be > 0")
        self.world_model = world_model
        self.register_buffer("capture_weight", torch.tensor(float(capture_weight)))

    @property
    def in_keys(self) -> list[NestedKey]:
        keys = self.tensor_keys
        return [keys.positions, keys.joint_action, keys.next_positions, keys.terminated]

    def _forward_value_estimator_keys(self, **kwargs) -> None:
        pass

    def _capture_loss(self, tensordict: TensorDictBase) -> torch.Tensor:
        logits = self.world_model.capture_head.logits(tensordict.get(self.tensor_keys.next_positions))  # [n]
        target = tensordict.get(self.tensor_keys.terminated).reshape(logits.shape).float()
        return F.binary_cross_entropy_with_logits(logits, target, pos_weight=self.capture_weight)

    def _inputs(self, tensordict: TensorDictBase) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        keys = self.tensor_keys
        return tensordict.get(keys.positions), tensordict.get(keys.joint_action), tensordict.get(keys.next_positions)


class MSEWorldModelLoss(_WorldModelLoss):
    """The thesis's loss: squared error of the predicted displacement, plus capture BCE."""

    out_keys = ["loss_delta", "loss_capture"]

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        positions, joint_action, next_positions = self._inputs(tensordict)
        predicted = self.world_model.raw_output(positions, joint_action)  # [n, 5, 2]
        target = displacement(positions, next_positions, self.world_model.size).float()
        return TensorDict(loss_delta=F.mse_loss(predicted, target), loss_capture=self._capture_loss(tensordict))


class CategoricalWorldModelLoss(_WorldModelLoss):
    """Cross-entropy of every entity's observed move, plus capture BCE."""

    out_keys = ["loss_displacement", "loss_capture"]

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        positions, joint_action, next_positions = self._inputs(tensordict)
        logits = self.world_model.raw_output(positions, joint_action)  # [n, 5 entities, 5 classes]
        target = displacement_class(positions, next_positions, self.world_model.size)  # [n, 5]
        return TensorDict(
            loss_displacement=F.cross_entropy(logits.flatten(0, -2), target.flatten()),
            loss_capture=self._capture_loss(tensordict),
        )


def make_world_model_loss(world_model: WorldModel | CategoricalWorldModel, capture_weight: float = 1.0) -> LossModule:
    """The loss that trains ``world_model``'s kind."""
    loss = {"mse": MSEWorldModelLoss, "categorical": CategoricalWorldModelLoss}[world_model.kind]
    return loss(world_model, capture_weight)
