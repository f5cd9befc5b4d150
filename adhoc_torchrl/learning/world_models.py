"""The ad hoc agent's learned models of the task: what a joint action does to a state.

- ``WorldModel`` (thesis §4.4): regression of the change of the 10 state
  features given the joint action; its prediction is the most likely next state.
- ``CategoricalWorldModel``: per entity a distribution over its displacement,
  so sampled next states are valid and the random prey is modelled as random.
- ``CaptureHead``: part of both, it learns whether a state is a capture so that
  planning never reads the true reward.

The planner calls ``sample_next``; it runs without autograd and loops over
nothing but the five entities.
"""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from adhoc_torchrl.envs.rules import NUM_ENTITIES, check_size
from adhoc_torchrl.envs.torus import torus_tables
from adhoc_torchrl.learning.conflicts import any_clash, resolve_conflicts
from adhoc_torchrl.learning.features import (
    CAPTURE_FEATURES,
    DISPLACEMENTS,
    WORLD_INPUTS,
    capture_features,
    check_state,
    world_inputs,
)
from adhoc_torchrl.learning.networks import EntityMLP, mlp
from adhoc_torchrl.learning.sampling import sample_categorical, softmax


class CaptureHead(TensorDictModuleBase):
    """Learned termination: the logit that a state is a capture.

    It reads the state the step leads to (``("next", "positions")``), so a
    sampled next state and its capture flag always agree; it is trained on the
    observed next states and ``("next", "terminated")``.
    """

    def __init__(self, size: int, hidden: int = 128):
        super().__init__()
        self.size = check_size(size)
        self.net = mlp(CAPTURE_FEATURES, 1, hidden)
        self.in_keys = [("next", "positions")]
        self.out_keys = [("next", "capture_logit")]

    def logits(self, positions: torch.Tensor) -> torch.Tensor:
        """[..., 5, 2] -> [...] capture logits."""
        return self.net(capture_features(positions, self.size)).squeeze(-1)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        return tensordict.set(self.out_keys[0], self.logits(tensordict.get(self.in_keys[0])))

    @torch.no_grad()
    def captured(self, positions: torch.Tensor) -> torch.Tensor:
        """[..., 5, 2] -> [...] bool: the head's verdict (probability above one half)."""
        return self.logits(positions) > 0


class _PursuitWorldModel(TensorDictModuleBase):
    """What both world models share: inputs, the capture head, ``sample_next``.

    Inputs (``features.world_inputs``): ``"absolute"``, the 10 coordinates of the thesis,
    or ``"relative"``, the 8 offsets of the predators from the prey, each with the 16
    one-hot joint-action features, through one ``mlp``; or ``"egocentric"``, each
    entity's own view, through an ``EntityMLP`` (one network for the prey, one shared by
    the predators). Subclasses define ``forward`` (the trained output) and how to turn
    it into next states: ``most_likely_next`` and ``_sample_proposal``.
    """

    kind: str
    _outputs: int

    def __init__(self, size: int, hidden: int = 128, inputs: str = "absolute", prey_hidden: int = 0):
        super().__init__()
        if inputs not in WORLD_INPUTS:
            raise ValueError(f"inputs={inputs!r} is invalid: choose one of {', '.join(WORLD_INPUTS)}")
        per_entity = inputs == "egocentric"
        if prey_hidden and not per_entity:
            raise ValueError(f"prey_hidden={prey_hidden} needs inputs='egocentric' (only there has the prey a network of its own)")
        self.size = check_size(size)
        self.hidden = hidden
        self.inputs = inputs
        self.net = (EntityMLP(WORLD_INPUTS[inputs], self._outputs // NUM_ENTITIES, hidden, prey_hidden)
                    if per_entity else mlp(WORLD_INPUTS[inputs], self._outputs, hidden))
        self.capture_head = CaptureHead(size, hidden)
        self.in_keys = ["positions", "joint_action"]

    def network_inputs(self, positions: torch.Tensor, joint_action: torch.Tensor) -> torch.Tensor:
        """[..., 5, 2], [..., 4] -> the network's input: [..., F], or [..., 5, F] (egocentric)."""
        return world_inputs(self.inputs, positions, joint_action, self.size)

    def _raw(self, positions: torch.Tensor, joint_action: torch.Tensor) -> torch.Tensor:
        """-> [..., 5 * outputs per entity], the entities' outputs side by side."""
        output = self.net(self.network_inputs(positions, joint_action))
        return output.flatten(-2) if self.inputs == "egocentric" else output

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        output = self.raw_output(tensordict.get("positions"), tensordict.get("joint_action"))
        return tensordict.set(self.out_keys[0], output)

    def _settle(
        self, cells: torch.Tensor, proposed: torch.Tensor, rows: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Clashing entities sent back to their cells: flat cell ids [B, 5] ->
        (next positions [B, 5, 2], repaired [B]). ``rows`` ([K] indices), where
        given, are the only worlds that may clash: the others are valid as proposed."""
        if rows is None:
            next_cells, repaired = resolve_conflicts(cells, proposed)
        else:
            next_cells, repaired = proposed, torch.zeros(proposed.shape[:-1], dtype=torch.bool, device=cells.device)
            if rows.numel():
                next_cells[rows], repaired[rows] = resolve_conflicts(cells[rows], proposed[rows])
        return torus_tables(self.size, cells.device).cells(next_cells), repaired

    def _sample_proposal(
        self, positions: torch.Tensor, joint_action: torch.Tensor, generator: torch.Generator | None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        raise NotImplementedError

    @torch.no_grad()
    def sample_next(
        self, positions: torch.Tensor, joint_action: torch.Tensor, generator: torch.Generator | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """[B, 5, 2], [B, 4] -> (next positions [B, 5, 2] long, captured [B] bool).

        The next state is valid (five distinct cells on the torus); ``captured``
        is the capture head's verdict on it.
        """
        check_state(positions, joint_action)
        next_positions, _ = self._sample_proposal(positions, joint_action, generator)
        return next_positions, self.capture_head.captured(next_positions)


class WorldModel(_PursuitWorldModel):
    """The thesis's world model: regression of each entity's displacement (MSE).

    ``forward`` writes ``"predicted_delta"`` [..., 5, 2] (float). A prediction
    becomes a state by rounding, adding and wrapping onto the torus. Repair,
    never silent: an entity whose rounded displacement is no pursuit move
    (e.g. diagonal), or whose cell would be shared, stays where it is; the
    ``repaired`` flag of ``most_likely_next`` says where that happened. The
    model is deterministic, so ``sample_next`` is the most likely next state
    (its generator is unused).
    """

    kind = "mse"
    _outputs = 2 * NUM_ENTITIES

    def __init__(self, size: int, hidden: int = 128, inputs: str = "absolute", prey_hidden: int = 0):
        super().__init__(size, hidden, inputs, prey_hidden)
        self.out_keys = ["predicted_delta"]

    def raw_output(self, positions: torch.Tensor, joint_action: torch.Tensor) -> torch.Tensor:
        """[..., 5, 2], [..., 4] -> predicted displacement [..., 5, 2]."""
        return self._raw(positions, joint_action).unflatten(-1, (NUM_ENTITIES, 2))

    @torch.no_grad()
    def most_likely_next(
        self, positions: torch.Tensor, joint_action: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """-> (next positions [..., 5, 2] long, repaired [...] bool)."""
        step = self.raw_output(positions, joint_action).round().long()
        legal = step.abs().sum(-1, keepdim=True) <= 1  # [..., 5, 1]
        tables = torus_tables(self.size, positions.device)
        proposed = tables.ids(torch.remainder(positions + torch.where(legal, step, 0), self.size))
        next_positions, clashed = self._settle(tables.ids(positions), proposed)
        return next_positions, clashed | ~legal.squeeze(-1).all(-1)

    def _sample_proposal(self, positions, joint_action, generator):
        return self.most_likely_next(positions, joint_action)


class CategoricalWorldModel(_PursuitWorldModel):
    """Per entity, a distribution over its displacement (up/down/left/right/stay).

    ``forward`` writes ``"displacement_logits"`` [..., 5, 5] (entities x
    classes in ``torus.DELTAS`` order), trained with cross-entropy. Sampling
    draws the five moves independently, redraws worlds whose entities would
    share a cell (up to ``max_redraws`` times: the model's distribution
    conditioned on a valid state), and sends the entities of any world still
    in conflict back to their cells, as ``WorldModel`` does.
    """

    kind = "categorical"
    _outputs = NUM_ENTITIES * DISPLACEMENTS

    def __init__(self, size: int, hidden: int = 128, inputs: str = "absolute", prey_hidden: int = 0, max_redraws: int = 8):
        super().__init__(size, hidden, inputs, prey_hidden)
        if isinstance(max_redraws, bool) or not isinstance(max_redraws, int) or max_redraws < 0:
            raise ValueError(f"max_redraws={max_redraws!r} is invalid: must be an integer >= 0")
        self.max_redraws = max_redraws
        self.out_keys = ["displacement_logits"]

    def raw_output(self, positions: torch.Tensor, joint_action: torch.Tensor) -> torch.Tensor:
        """[..., 5, 2], [..., 4] -> displacement logits [..., 5 entities, 5 classes]."""
        return self._raw(positions, joint_action).unflatten(-1, (NUM_ENTITIES, DISPLACEMENTS))

    @torch.no_grad()
    def displacement_probs(self, positions: torch.Tensor, joint_action: torch.Tensor) -> torch.Tensor:
        """[..., 5, 2], [..., 4] -> [..., 5, 5]: each entity's move distribution."""
        return softmax(self.raw_output(positions, joint_action))

    @torch.no_grad()
    def most_likely_next(
        self, positions: torch.Tensor, joint_action: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Each entity's most likely move: -> (next positions [..., 5, 2], repaired [...])."""
        tables = torus_tables(self.size, positions.device)
        cells = tables.ids(positions)
        return self._settle(cells, tables.step(cells, self.raw_output(positions, joint_action).argmax(-1)))

    def _sample_proposal(self, positions, joint_action, generator):
        probs = self.displacement_probs(positions, joint_action)  # [B, 5, 5]
        tables = torus_tables(self.size, positions.device)
        cells = tables.ids(positions)  # [B, 5]
        proposed = tables.step(cells, sample_categorical(probs, generator))
        bad = any_clash(proposed).nonzero().squeeze(-1)  # [K] worlds to redraw
        if bad.numel() and self.max_redraws:
            # All redraws of the clashing worlds at once, the first valid one kept: the
            # law of redrawing one at a time, without a loop of small ops and syncs.
            redraws = tables.step(cells[bad], sample_categorical(probs[bad], generator, self.max_redraws))  # [R, K, 5]
            valid = ~any_clash(redraws)  # [R, K]
            still = bad[~valid.any(0)]  # [K'] worlds with no valid redraw: the last one, repaired below
            valid[-1] = True
            first = valid.to(torch.uint8).argmax(0, keepdim=True)  # [1, K]
            proposed[bad] = redraws.gather(0, first.unsqueeze(-1).expand(1, *redraws.shape[1:])).squeeze(0)
            bad = still
        return self._settle(cells, proposed, bad)


WORLD_MODELS: dict[str, type[_PursuitWorldModel]] = {"mse": WorldModel, "categorical": CategoricalWorldModel}


def make_world_model(
    kind: str, size: int, hidden: int = 128, inputs: str = "absolute", prey_hidden: int = 0
) -> _PursuitWorldModel:
    """The world model named by config (``"mse"``: the thesis's, or ``"categorical"``),
    reading the state as ``inputs`` (``"absolute"``, the thesis's, ``"relative"`` or ``"egocentric"``);
    with egocentric inputs the prey's network has ``prey_hidden`` units a layer (0: ``hidden``)."""
    if kind not in WORLD_MODELS:
        raise ValueError(f"world model {kind!r} is unknown: choose one of {', '.join(WORLD_MODELS)}")
    return WORLD_MODELS[kind](size, hidden, inputs, prey_hidden)
