"""The learned models measured against the true ones, on the states of an evaluation's play.

In the pursuit domain the true team and the true rules are known, so the models a learning
agent plans with (``Agent.planned_models``) can be scored against them at every checkpoint
(docs/learning.md, "Models against the truth"). On up to ``eval.truth_states`` of the
(state, joint action) pairs the evaluation played, drawn without replacement:

- **teammates**: the model's per-teammate action distribution ``q`` against the true
  team's ``p`` (its rule with its random tie-breaks and fallbacks, estimated from
  ``eval.truth_team_draws`` independent draws per state): cross-entropy
  ``-sum_a p(a) log q(a)``, ``KL(p || q)``, and the share of (state, teammate) pairs whose
  most likely model action the true team can take (``p > 0``: a top hit);
- **world**: the model's next-state distribution (the shares of ``eval.truth_world_samples``
  draws of its ``sample_next``, what the planner samples) against the true transition's,
  exact (every prey move with every turn order, ``rules.transition_outcomes``), given
  the state and the joint action played: the total-variation distance, and
  ``KL(true || model)`` with the model's shares floored at ``KL_FLOOR`` and renormalised
  over both supports, so a true outcome the model never samples costs about
  ``log(1 / floor)`` instead of infinity;
- **capture head**: its error rate on the true next states (each state's exact outcome
  distribution), and on the captures among them.

Sampling error: the true transition, and so the capture scores, are exact. Each share of
the team's estimated distribution has a standard error of at most ``0.5 / sqrt(draws)``
(0.022 at 512; a deterministic choice is exact), which leaves the cross-entropy unbiased and
reads the KL high by about ``(k - 1) / (2 draws)`` nats for ``k`` possible actions (0.003 at
512). The model's next-state shares are exact for the deterministic ``mse`` model; for the
``categorical`` one they read the TV high by at most ``0.5 sqrt((m - 1) / samples)`` for
``m`` outcomes (0.06 for 5 at 256).

Only this metric (and the env) reads the true team and rules. The agent is only read: its
models are asked for probabilities and samples on this metric's own stream (``truth``), so
the agent's and the env's streams are untouched and its decisions the same with the metric
on or off.
"""
from __future__ import annotations

import torch
import torch.nn.functional as F
from tensordict import TensorDictBase

from adhoc_torchrl.agents.base import PlannedModels
from adhoc_torchrl.envs.adhoc_env import TEAMMATES
from adhoc_torchrl.envs.rules import NUM_ENTITIES, outcome_count, transition_outcomes
from adhoc_torchrl.envs.teams import TeamPolicy
from adhoc_torchrl.envs.torus import NUM_MOVES, torus_tables
from adhoc_torchrl.learning.precision import PlannerCopy, computing_module
from adhoc_torchrl.learning.teammate_model import TeammateModel
from adhoc_torchrl.learning.world_models import CategoricalWorldModel, WorldModel
from adhoc_torchrl.seeding import evaluation_seed, stream_seed

KL_FLOOR = 1e-3  # the least share the world KL gives an outcome, before renormalising: a missed one costs about log(1000) = 6.9 nats
CHUNK_ROWS = 1 << 16  # the most rows (states x draws) one call of a team or a model is handed


class PlayedTransitions:
    """The (state, joint action) pairs an evaluation played, as they come (``play_episodes``'
    ``on_transition``), kept compact on the CPU; ``state_dict`` is what a snapshot of an
    unfinished evaluation keeps, and builds it again."""

    def __init__(self, state: dict[str, torch.Tensor] | None = None):
        self.positions: list[torch.Tensor] = [] if state is None else [state["positions"]]
        self.joint_actions: list[torch.Tensor] = [] if state is None else [state["joint_actions"]]

    def __call__(self, transitions: TensorDictBase) -> None:
        joint = torch.cat((transitions.get("action").view(-1, 1), transitions.get(("next", "teammate_action"))), dim=-1)
        self.positions.append(transitions.get("positions").to("cpu", torch.int16))
        self.joint_actions.append(joint.to("cpu", torch.int8))

    def state_dict(self) -> dict[str, torch.Tensor]:
        """positions [n, 5, 2] int16 and joint_actions [n, 4] int8 (agent first, then teammates 1..3)."""
        return {
            "positions": torch.cat([torch.empty(0, NUM_ENTITIES, 2, dtype=torch.int16), *self.positions]),
            "joint_actions": torch.cat([torch.empty(0, NUM_ENTITIES - 1, dtype=torch.int8), *self.joint_actions]),
        }


def truth_stream(seed: int, after_episodes: int, device: torch.device | str = "cpu") -> torch.Generator:
    """The metric's stream at checkpoint ``after_episodes``: fixed by the run seed and the
    checkpoint alone, apart from every stream the agent and the env draw from."""
    return torch.Generator(device=device).manual_seed(evaluation_seed(stream_seed(seed, "truth"), after_episodes))


@torch.no_grad()
def measure(
    models: PlannedModels, played: PlayedTransitions, team: TeamPolicy, size: int, prey_can_stay: bool, *,
    states: int, team_draws: int, world_samples: int, generator: torch.Generator,
) -> dict[str, float]:
    """The ``truth/*`` scores (module docstring) of ``models`` on up to ``states`` of the
    ``played`` pairs, chosen with ``generator``, which also drives every draw; the
    teammate scores where ``models`` has a teammate model, the world and capture
    scores where it has a world model. -> names without the ``truth/`` prefix."""
    played_pairs = played.state_dict()
    device = generator.device
    pick = torch.randperm(played_pairs["positions"].shape[0], generator=generator, device=device)[:states].sort().values.cpu()
    positions = played_pairs["positions"][pick].to(device, torch.long)
    joint = played_pairs["joint_actions"][pick].to(device, torch.long)
    scores = {"states": float(pick.numel())}
    if models.teammates is not None:
        scores |= teammate_scores(models.teammates, team, positions, size, team_draws, generator)
    if models.world is not None:
        scores |= world_scores(models.world, positions, joint, size, prey_can_stay, world_samples, generator)
    return scores


def team_action_shares(
    team: TeamPolicy, positions: torch.Tensor, size: int, draws: int, generator: torch.Generator
) -> torch.Tensor:
    """Each teammate's action distribution under ``team`` at each state, as the shares of
    ``draws`` independent draws of its rule: positions [B, 5, 2] -> [B, 3, 4] float64.
    A deterministic choice is exact; a random one has a standard error of at most
    ``0.5 / sqrt(draws)`` per share."""
    shares = []
    for chunk in positions.split(max(1, CHUNK_ROWS // draws)):
        actions = team(chunk.repeat_interleave(draws, 0), size, generator)[:, 1:]  # [c * draws, 3]
        counts = F.one_hot(actions, NUM_MOVES).view(chunk.shape[0], draws, TEAMMATES, NUM_MOVES).sum(1)
        shares.append(counts.double() / draws)
    return torch.cat(shares)


def teammate_scores(
    model: TeammateModel | PlannerCopy, team: TeamPolicy, positions: torch.Tensor, size: int, draws: int, generator: torch.Generator
) -> dict[str, float]:
    """Cross-entropy and KL (nats) of the teammate model against the true team, and its
    top-hit rate, each the mean over states and teammates."""
    return scores_against_shares(model, positions, team_action_shares(team, positions, size, draws, generator))


def scores_against_shares(model: TeammateModel | PlannerCopy, positions: torch.Tensor, truth: torch.Tensor) -> dict[str, float]:
    """``teammate_scores`` against given true shares [B, 3, 4] (``team_action_shares``), so
    that several models can be scored on one draw of them."""
    log_model = computing_module(model).logits(positions).log_softmax(-1).double()  # [B, 3, 4]
    cross = -torch.where(truth > 0, truth * log_model, 0.0).sum(-1)
    entropy = -torch.special.xlogy(truth, truth).sum(-1)
    hit = truth.gather(-1, log_model.argmax(-1, keepdim=True)) > 0
    return {
        "teammate_cross_entropy": cross.mean().item(),
        "teammate_kl": (cross - entropy).mean().item(),
        "teammate_top_hit": hit.double().mean().item(),
    }


def state_keys(positions: torch.Tensor, size: int) -> torch.Tensor:
    """One integer per state, equal for equal states: [..., 5, 2] -> [...] int64 (the five
    cell ids as digits in base N^2, below 2^57 for N <= 50)."""
    ids = torus_tables(size, positions.device).ids(positions)  # [..., 5]
    place = (size * size) ** torch.arange(NUM_ENTITIES, device=positions.device)
    return (ids * place).sum(-1)


def keyed_states(keys: torch.Tensor, size: int) -> torch.Tensor:
    """The states of ``state_keys``: [...] int64 -> [..., 5, 2]."""
    place = (size * size) ** torch.arange(NUM_ENTITIES, device=keys.device)
    return torus_tables(size, keys.device).cells((keys.unsqueeze(-1) // place) % (size * size))


def distribution_distances(true_keys: torch.Tensor, model_keys: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """KL(true || model) with the floor, and total variation, per row: the true distribution
    is uniform over the M entries of ``true_keys`` [B, M], the model's over the K of
    ``model_keys`` [B, K] (repeats add up) -> ([B], [B]) float64."""
    batch, m, k = true_keys.shape[0], true_keys.shape[1], model_keys.shape[1]
    keys, order = torch.cat((true_keys, model_keys), 1).sort(1)  # [B, M + K]
    true_share = torch.cat((torch.full((m,), 1.0 / m), torch.zeros(k))).to(keys.device, torch.float64)
    model_share = torch.cat((torch.zeros(m), torch.full((k,), 1.0 / k))).to(keys.device, torch.float64)
    true_weight = true_share.expand(batch, -1).gather(1, order)
    model_weight = model_share.expand(batch, -1).gather(1, order)
    first = torch.ones_like(keys, dtype=torch.bool)
    first[:, 1:] = keys[:, 1:] != keys[:, :-1]
    outcome = first.cumsum(1) - 1  # each entry's distinct outcome, [B, M + K]
    p = torch.zeros_like(true_weight).scatter_add_(1, outcome, true_weight)
    q = torch.zeros_like(model_weight).scatter_add_(1, outcome, model_weight)
    present = torch.zeros_like(first).scatter_(1, outcome, True)
    floored = torch.where(present, q.clamp_min(KL_FLOOR), 0.0)
    floored = floored / floored.sum(1, keepdim=True)
    kl = torch.where(p > 0, p * (p.log() - floored.log()), 0.0).sum(1)
    return kl, 0.5 * (p - q).abs().sum(1)


def world_scores(
    world: WorldModel | CategoricalWorldModel | PlannerCopy, positions: torch.Tensor, joint: torch.Tensor, size: int, prey_can_stay: bool, samples: int,
    generator: torch.Generator,
) -> dict[str, float]:
    """The world model's KL and total variation against the true transition (means over
    states), and its capture head's error rate on the true next states (and on their
    captures, where there are any)."""
    per_chunk = max(1, CHUNK_ROWS // max(samples, outcome_count(prey_can_stay)))
    head = computing_module(world).capture_head
    kl, tv, wrong, captures = [], [], [], []
    for chunk, actions in zip(positions.split(per_chunk), joint.split(per_chunk)):
        outcomes, captured = transition_outcomes(chunk, actions, size, prey_can_stay)  # [c, M, 5, 2], [c, M]
        sampled, _ = world.sample_next(chunk.repeat_interleave(samples, 0), actions.repeat_interleave(samples, 0), generator)
        true_keys = state_keys(outcomes, size)
        distances = distribution_distances(true_keys, state_keys(sampled.view(chunk.shape[0], samples, -1, 2), size))
        kl.append(distances[0])
        tv.append(distances[1])
        # the head once per distinct outcome: a state has a few distinct ones among its M
        distinct, inverse = true_keys.unique(return_inverse=True)
        wrong.append(head.captured(keyed_states(distinct, size))[inverse] != captured)
        captures.append(captured)
    wrong_at, captured_at = torch.cat(wrong), torch.cat(captures)
    scores = {
        "world_kl": torch.cat(kl).mean().item(),
        "world_tv": torch.cat(tv).mean().item(),
        "capture_error": wrong_at.double().mean().item(),
    }
    if bool(captured_at.any()):
        scores["capture_error_on_captures"] = wrong_at[captured_at].double().mean().item()
    return scores
