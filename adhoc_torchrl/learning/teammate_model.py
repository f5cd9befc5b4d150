"""``TeammateModel``: the ad hoc agent's learned model of its teammates, from a
teammate's own view of the state to the distribution of its action.

The planner calls ``action_probs`` / ``sample_actions`` (the teammates' moves) and
``sample_as_team`` (predator 0 moving as the team would); these run without autograd.
"""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from adhoc_torchrl.envs.rules import check_size
from adhoc_torchrl.envs.torus import NUM_MOVES
from adhoc_torchrl.learning.config import TEAMMATE_MODEL_KINDS
from adhoc_torchrl.learning.features import TEAMMATE_INPUTS, check_state, own_features, teammate_features
from adhoc_torchrl.learning.networks import PerSlotMLP, mlp
from adhoc_torchrl.learning.sampling import sample_categorical, softmax


class TeammateModel(TensorDictModuleBase):
    """Distribution of each teammate's action, from its own view (features.teammate_features).

    F -> hidden -> hidden -> 4 with ReLU, F = ``features.TEAMMATE_INPUTS[inputs]`` (8 for
    the thesis's view); softmax of the output gives the probabilities. ``slots="shared"``
    (the thesis's): one network for every teammate, which suits a homogeneous team;
    ``"per_slot"``: one network per teammate slot (``PerSlotMLP``), for teams whose
    members differ. ``forward`` writes the logits of teammates 1..3.
    """

    kind = "teammate"

    def __init__(self, size: int, hidden: int = 128, slots: str = "shared", inputs: str = "thesis"):
        super().__init__()
        if slots not in TEAMMATE_MODEL_KINDS:
            raise ValueError(f"teammate model {slots!r} is unknown: choose one of {', '.join(TEAMMATE_MODEL_KINDS)}")
        if inputs not in TEAMMATE_INPUTS:
            raise ValueError(f"teammate inputs {inputs!r} are unknown: choose one of {', '.join(TEAMMATE_INPUTS)}")
        self.size = check_size(size)
        self.hidden = hidden
        self.slots = slots
        self.inputs = inputs
        width = TEAMMATE_INPUTS[inputs]
        self.net = mlp(width, NUM_MOVES, hidden) if slots == "shared" else PerSlotMLP(width, NUM_MOVES, hidden)
        self.in_keys = ["positions"]
        self.out_keys = ["teammate_logits"]

    def logits(self, positions: torch.Tensor) -> torch.Tensor:
        """[..., 5, 2] -> [..., 3, 4] action logits of teammates 1..3."""
        return self.net(teammate_features(positions, self.size, self.inputs))

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        return tensordict.set(self.out_keys[0], self.logits(tensordict.get(self.in_keys[0])))

    @torch.no_grad()
    def action_probs(self, positions: torch.Tensor) -> torch.Tensor:
        """[B, 5, 2] -> [B, 3, 4]: probabilities of teammates 1..3's actions."""
        check_state(positions)
        return softmax(self.logits(positions))

    @torch.no_grad()
    def sample_actions(self, positions: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
        """[B, 5, 2] -> [B, 3] long: one sampled action per teammate."""
        return sample_categorical(self.action_probs(positions), generator)

    @torch.no_grad()
    def own_probs(self, positions: torch.Tensor) -> torch.Tensor:
        """[B, 5, 2] -> [B, 4]: how the teammates would act in predator 0's place: the
        (first slot's) network on predator 0's own view."""
        check_state(positions)
        net = self.net.own if isinstance(self.net, PerSlotMLP) else self.net
        return softmax(net(own_features(positions, self.size, self.inputs)))

    @torch.no_grad()
    def sample_as_team(self, positions: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
        """[B, 5, 2] -> [B] long: predator 0's move drawn from ``own_probs``."""
        return sample_categorical(self.own_probs(positions), generator)
