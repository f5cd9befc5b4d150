"""The ad hoc agent's learned models of its teammates and of the task.

- ``TeammateModel``: one network shared by the (homogeneous) teammates, from
  a teammate's own view of the state to the distribution of its action.
- ``WorldModel`` (thesis §4.4): regression of the change of the 10 state
  features given the joint action; its prediction is the most likely next state.
- ``CategoricalWorldModel``: per entity a distribution over its displacement,
  so sampled next states are valid and the random prey is modelled as random.
- ``CaptureHead``: part of both world models, it learns whether a state is a
  capture so that planning never reads the true reward.

The planner uses ``TeammateModel.action_probs`` / ``sample_actions`` and
``sample_next`` of either world model; these run without autograd and loop
over nothing but the five entities.

The four share the MLP builder, the feature and sampling helpers and the
conflict repair, so they stay in one module (past 250 lines).
"""
from __future__ import annotations

import itertools

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import nn

from adhoc_torchrl.learning.features import (
    CAPTURE_FEATURES,
    DISPLACEMENTS,
    JOINT_ACTION_FEATURES,
    STATE_FEATURES,
    TEAMMATE_FEATURES,
    capture_features,
    joint_action_one_hot,
    own_features,
    state_features,
    teammate_features,
)
from adhoc_torchrl.envs.torus import NUM_MOVES, torus_tables
from adhoc_torchrl.learning.config import TEAMMATE_MODEL_KINDS
from adhoc_torchrl.envs.rules import NUM_ENTITIES, NUM_PREDATORS, check_size


def mlp(inputs: int, outputs: int, hidden: int) -> nn.Sequential:
    """Two hidden ReLU layers, linear output (the thesis's Figures 5.2 and 5.3)."""
    if isinstance(hidden, bool) or not isinstance(hidden, int) or hidden < 1:
        raise ValueError(f"hidden={hidden!r} is invalid: must be a positive integer")
    return nn.Sequential(
        nn.Linear(inputs, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, outputs)
    )


def softmax(logits: torch.Tensor) -> torch.Tensor:
    """Softmax over the last dim; written out because ``Tensor.softmax`` over a last
    dim of 4 or 5 is ~3x slower on CPU, and the planner calls this every simulated step."""
    weights = (logits - logits.amax(-1, keepdim=True)).exp()
    return weights / weights.sum(-1, keepdim=True)


def sample_categorical(
    probs: torch.Tensor, generator: torch.Generator | None = None, draws: int | None = None
) -> torch.Tensor:
    """One draw per row of ``probs[..., K]`` by inverting the CDF: -> [...] long,
    or ``draws`` independent ones: -> [draws, ...].

    Cheaper than ``torch.multinomial`` for many small distributions.
    """
    leading = () if draws is None else (draws,)
    u = torch.rand((*leading, *probs.shape[:-1], 1), generator=generator, device=probs.device, dtype=probs.dtype)
    return (probs.cumsum(-1) < u).sum(-1).clamp_max(probs.shape[-1] - 1)


def clashes(cells: torch.Tensor) -> torch.Tensor:
    """Which entities share their cell with another: flat cell ids [..., 5] -> [..., 5] bool."""
    same = cells.unsqueeze(-1) == cells.unsqueeze(-2)  # [..., 5, 5]
    return same.sum(-1) > 1


_ENTITY_PAIRS = tuple(itertools.combinations(range(NUM_ENTITIES), 2))


def any_clash(cells: torch.Tensor) -> torch.Tensor:
    """Whether any two entities share a cell: flat cell ids [..., 5] -> [...] bool.

    ``clashes(cells).any(-1)``, as ten column comparisons: several times cheaper
    than the [..., 5, 5] table, and the sampler asks it of every simulated step.
    """
    clash = cells[..., 0] == cells[..., 1]
    for i, j in _ENTITY_PAIRS[1:]:
        clash |= cells[..., i] == cells[..., j]
    return clash


def resolve_conflicts(cells: torch.Tensor, proposed: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Send entities that would share a cell back to their current cell.

    cells, proposed: flat cell ids [..., 5] -> (valid next cells [..., 5],
    repaired [...] bool: whether anything had to be sent back). Sending one
    back can clash with an entity that moved into its cell, so it repeats;
    each round sends back at least one mover, and the current (valid) state
    is the fixed point, so five rounds suffice.
    """
    repaired = torch.zeros(proposed.shape[:-1], dtype=torch.bool, device=proposed.device)
    for _ in range(NUM_ENTITIES):
        clash = clashes(proposed)  # [..., 5]
        if not bool(clash.any()):
            break
        proposed = torch.where(clash, cells, proposed)
        repaired |= clash.any(-1)
    return proposed, repaired


def _check_state(positions: torch.Tensor, joint_action: torch.Tensor | None = None) -> None:
    if positions.dim() != 3 or positions.shape[-2:] != (NUM_ENTITIES, 2):
        raise ValueError(f"positions of shape {tuple(positions.shape)} are invalid: expected [B, {NUM_ENTITIES}, 2]")
    if joint_action is not None and joint_action.shape != (*positions.shape[:-2], NUM_PREDATORS):
        raise ValueError(
            f"joint_action of shape {tuple(joint_action.shape)} is invalid: expected "
            f"{[*positions.shape[:-2], NUM_PREDATORS]} (one action per predator)"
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


class TeammateModel(TensorDictModuleBase):
    """Distribution of each teammate's action, from its own view (features.teammate_features).

    8 -> hidden -> hidden -> 4 with ReLU; softmax of the output gives the
    probabilities. ``slots="shared"`` (the thesis's): one network for every
    teammate, which suits a homogeneous team; ``"per_slot"``: one network per
    teammate slot (``PerSlotMLP``), for teams whose members differ. ``forward``
    writes the logits of teammates 1..3.
    """

    kind = "teammate"

    def __init__(self, size: int, hidden: int = 128, slots: str = "shared"):
        super().__init__()
        if slots not in TEAMMATE_MODEL_KINDS:
            raise ValueError(f"teammate model {slots!r} is unknown: choose one of {', '.join(TEAMMATE_MODEL_KINDS)}")
        self.size = check_size(size)
        self.hidden = hidden
        self.slots = slots
        self.net = mlp(TEAMMATE_FEATURES, NUM_MOVES, hidden) if slots == "shared" else PerSlotMLP(
            TEAMMATE_FEATURES, NUM_MOVES, hidden)
        self.in_keys = ["positions"]
        self.out_keys = ["teammate_logits"]

    def logits(self, positions: torch.Tensor) -> torch.Tensor:
        """[..., 5, 2] -> [..., 3, 4] action logits of teammates 1..3."""
        return self.net(teammate_features(positions, self.size))

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        return tensordict.set(self.out_keys[0], self.logits(tensordict.get(self.in_keys[0])))

    @torch.no_grad()
    def action_probs(self, positions: torch.Tensor) -> torch.Tensor:
        """[B, 5, 2] -> [B, 3, 4]: probabilities of teammates 1..3's actions."""
        _check_state(positions)
        return softmax(self.logits(positions))

    @torch.no_grad()
    def sample_actions(self, positions: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
        """[B, 5, 2] -> [B, 3] long: one sampled action per teammate."""
        return sample_categorical(self.action_probs(positions), generator)

    @torch.no_grad()
    def own_probs(self, positions: torch.Tensor) -> torch.Tensor:
        """[B, 5, 2] -> [B, 4]: how the teammates would act in predator 0's place: the
        (first slot's) network on predator 0's own view."""
        _check_state(positions)
        net = self.net.own if isinstance(self.net, PerSlotMLP) else self.net
        return softmax(net(own_features(positions, self.size)))

    @torch.no_grad()
    def sample_as_team(self, positions: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
        """[B, 5, 2] -> [B] long: predator 0's move drawn from ``own_probs``."""
        return sample_categorical(self.own_probs(positions), generator)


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

    Inputs are the 10 state features and the 16 one-hot joint-action features.
    Subclasses define ``forward`` (the trained output) and how to turn it into
    next states: ``most_likely_next`` and ``_sample_proposal``.
    """

    kind: str
    _outputs: int

    def __init__(self, size: int, hidden: int = 128):
        super().__init__()
        self.size = check_size(size)
        self.hidden = hidden
        self.net = mlp(STATE_FEATURES + JOINT_ACTION_FEATURES, self._outputs, hidden)
        self.capture_head = CaptureHead(size, hidden)
        self.in_keys = ["positions", "joint_action"]

    def _raw(self, positions: torch.Tensor, joint_action: torch.Tensor) -> torch.Tensor:
        inputs = torch.cat((state_features(positions), joint_action_one_hot(joint_action)), dim=-1)
        return self.net(inputs)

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
        _check_state(positions, joint_action)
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

    def __init__(self, size: int, hidden: int = 128):
        super().__init__(size, hidden)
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

    def __init__(self, size: int, hidden: int = 128, max_redraws: int = 8):
        super().__init__(size, hidden)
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


def make_world_model(kind: str, size: int, hidden: int = 128) -> _PursuitWorldModel:
    """The world model named by config (``"mse"``: the thesis's, or ``"categorical"``)."""
    if kind not in WORLD_MODELS:
        raise ValueError(f"world model {kind!r} is unknown: choose one of {', '.join(WORLD_MODELS)}")
    return WORLD_MODELS[kind](size, hidden)
