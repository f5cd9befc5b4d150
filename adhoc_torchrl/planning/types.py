"""The planner's vocabulary: what it searches over, how it is set, what it returns.

Types only; nothing here knows the pursuit world.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Protocol

from adhoc_torchrl.settings import Settings, choice, integer, number

if TYPE_CHECKING:  # annotations only: the settings are checked before torch loads
    import torch


class Simulator(Protocol):
    """A batched, sampled step of the MDP the planning agent acts in.

    ``step(states[B, ...], actions[B], generator) -> (next_states[B, ...],
    reward[B] float, terminated[B] bool)``. States are integer tensors of a fixed
    per-state shape; two sampled next states are the same outcome when they are
    equal element-wise (with the same reward and termination).
    """

    num_actions: int

    def step(
        self, states: torch.Tensor, actions: torch.Tensor, generator: torch.Generator | None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]: ...


RolloutPolicy = Callable[["torch.Tensor", "torch.Generator | None"], "torch.Tensor"]
"""``(states[B, ...], generator) -> actions[B]``: the moves of a rollout."""

LeafValue = Callable[["torch.Tensor", "torch.Tensor"], "torch.Tensor"]
"""``(states[B, ...], steps_left[B]) -> values[B]``: the expected return of the next ``steps_left`` steps from each state."""

SelectionRule = Callable[["torch.Tensor", "torch.Tensor", float], "torch.Tensor"]
"""``(visits[M, A], value_sums[M, A], c) -> actions[M]``: the action taken at a decision node."""

RootSelection = Callable[["torch.Tensor", "torch.Tensor", "torch.Tensor"], "torch.Tensor"]
"""``(visits[M, A], value_sums[M, A], budget[M]) -> actions[M]``: the action taken at a root, given each tree's playout budget."""

RootChoice = Callable[["torch.Tensor", "torch.Tensor"], "torch.Tensor"]
"""``(visits[B, A], values[B, A]) -> actions[B]``: the action played, from the root statistics."""


@dataclass(frozen=True)
class SearchConfig(Settings):
    """UCT settings; defaults are the thesis's (§5.3): 1000 playouts, depth 10, c = 10."""

    playouts: int = integer(1000, minimum=1, doc="playouts per decision")
    depth: int = integer(10, minimum=1, doc="steps per playout, counted from the root: the tree's, then the rollout's")
    c: float = number(10.0, low=0, doc="UCT exploration constant")
    width: int = integer(8, minimum=1, doc="distinct sampled outcomes kept below one (node, action)")


ROLLOUTS = ("random", "team")
ROOTS = ("uct", "halving")
PRECISIONS = ("auto", "fp32", "bf16")  # auto: bf16 where the device computes it natively (learning/precision.py)


@dataclass(frozen=True)
class PlannerConfig(SearchConfig):
    """The ``planner`` section (``MCTSPolicy``'s settings): the search's own, the rollout
    moves, root parallelism, the precision of the learned networks it runs."""

    rollout: str = choice("random", ROLLOUTS, doc="random (the thesis) or team: predator 0 moves as the agent thinks the team would")
    rollout_epsilon: float = number(0.0, 0, 1, doc="team rollouts: the chance that predator 0 moves uniformly at random at a rollout step instead of the team's way; 0 always the team's way")
    root: str = choice("uct", ROOTS, doc="the root's action per playout: uct (the thesis) or halving: sequential halving over the root actions, the most visited one with the best mean played")
    value_weight: float = number(0.0, 0, 1, doc="a playout's score past the tree: (1 - w) its rollout's return + w a value of the steps left to the depth, learned from the agent's own episodes; 0 rolls out only (the thesis), 1 uses the value alone; agents that learn no models (plastic) roll out")
    parallel_batch: int = integer(1024, minimum=1, doc="root parallelism: trees per state = parallel_batch // states searched")
    min_tree_playouts: int = integer(8, minimum=1, doc="root parallelism: no tree with fewer playouts than this")
    precision: str = choice("auto", PRECISIONS, doc="the learned networks in the search (mcts, mcts_true_team, plastic_nn, mcts_library): auto is bf16 where the device computes it natively, else fp32; training stays fp32")


@dataclass
class SearchResult:
    action: torch.Tensor  # [B] long, the action played
    visits: torch.Tensor  # [B, A] playouts through each root action
    values: torch.Tensor  # [B, A] their mean return (0 where unvisited)
