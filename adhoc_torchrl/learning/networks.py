"""The networks the learned models are built from: the thesis's two-hidden-layer MLP,
one such MLP per teammate slot, and one for the prey beside one shared by the predators."""
from __future__ import annotations

import torch
from torch import nn

from adhoc_torchrl.envs.rules import NUM_PREDATORS, PREY


def mlp(inputs: int, outputs: int, hidden: int) -> nn.Sequential:
    """Two hidden ReLU layers, linear output (the thesis's Figures 5.2 and 5.3)."""
    if isinstance(hidden, bool) or not isinstance(hidden, int) or hidden < 1:
        raise ValueError(f"hidden={hidden!r} is invalid: must be a positive integer")
    return nn.Sequential(
        nn.Linear(inputs, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, outputs)
    )



class PerSlotMLP(nn.Module):
    """One ``mlp`` per teammate slot: [..., 3, F] -> [..., 3, out], slot k through network k.
    ``own`` reads predator 0's view ([..., F]) with slot 1's network (the first teammate's,
    as a mixed team's predator 0 plays its first member's rule)."""

    def __init__(self, inputs: int, outputs: int, hidden: int, slots: int = NUM_PREDATORS - 1):
        super().__init__()
        self.nets = nn.ModuleList(mlp(inputs, outputs, hidden) for _ in range(slots))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.stack([net(x[..., k, :]) for k, net in enumerate(self.nets)], dim=-2)

    def own(self, x: torch.Tensor) -> torch.Tensor:
        return self.nets[0](x)


class EntityMLP(nn.Module):
    """One ``mlp`` for the prey's row and one shared by the four predators' rows:
    [..., 5, F] -> [..., 5, out] (row 0 the prey, as ``features.egocentric_world_inputs``
    lays them out). The predators share weights because the rules treat them alike; the
    prey's network may be smaller (``prey_hidden`` units a layer, 0: ``hidden``): its move is
    a uniform draw whose mean a small network fits, where a large one also fits the draws' noise."""

    def __init__(self, inputs: int, outputs: int, hidden: int, prey_hidden: int = 0):
        super().__init__()
        self.prey = mlp(inputs, outputs, prey_hidden or hidden)
        self.predator = mlp(inputs, outputs, hidden)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.cat((self.prey(x[..., PREY : PREY + 1, :]), self.predator(x[..., PREY + 1 :, :])), dim=-2)
