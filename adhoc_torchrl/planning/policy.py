"""UCT planning as a TorchRL policy: state in, predator 0's action out."""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from tensordict.utils import NestedKey

from adhoc_torchrl.planning.action_selection import best_mean, best_of_most_visited, sequential_halving
from adhoc_torchrl.planning.search import epsilon_rollout, uct_search
from adhoc_torchrl.planning.types import LeafValue, PlannerConfig, RolloutPolicy, Simulator


ROOT_RULES = {"uct": (None, best_mean), "halving": (sequential_halving, best_of_most_visited)}
"""``planner.root`` -> (the rule at the root, None for UCT as in the tree; the choice of the action played)."""


class MCTSPolicy(TensorDictModuleBase):
    """Plans every decision with batched UCT over ``simulator``.

    Reads ``"positions"`` ([B, 5, 2]) and writes ``"action"`` ([B], the ad hoc
    agent's move), ``"root_visits"`` and ``"root_values"`` ([B, 4]: playouts
    through each root action and their mean return), so it drops into
    ``env.rollout(policy=...)`` of ``AdHocEnv`` or a collector. A row whose
    ``"terminated"`` entry (if the tensordict has one) is set is not searched:
    action 0, zero visits and values.

    Root parallelism: B states are searched in ``trees_for(B)`` trees each,
    sharing each state's playouts, so that a search steps about
    ``parallel_batch`` states at a time (simulator calls are far cheaper per
    state in big batches) while every tree keeps ``min_tree_playouts``
    playouts. Rollouts are uniformly random, or with ``config.rollout="team"``
    drawn from ``team_rollout`` (the team's way as the agent knows it; with
    ``config.rollout_epsilon`` a uniformly random move instead at that share of steps), and with
    ``config.value_weight`` > 0 mixed with or replaced by ``leaf_value``; the root's
    actions are chosen by UCT or, with ``config.root="halving"``, by sequential
    halving (``ROOT_RULES``). A single env's decision is thus still one batched
    search; ``bench/planner.py`` checks that its decisions agree with a one-tree
    search's as often as two one-tree searches agree. It draws from
    ``generator`` if given (an agent's stream), else from its own, seeded by
    ``seed``: same seed, same states, same actions.
    """

    def __init__(
        self,
        simulator: Simulator,
        config: PlannerConfig = PlannerConfig(),
        team_rollout: RolloutPolicy | None = None,
        leaf_value: LeafValue | None = None,
        seed: int | None = None,
        generator: torch.Generator | None = None,
        device: torch.device | str = "cpu",
        in_key: NestedKey = "positions",
        action_key: NestedKey = "action",
    ):
        super().__init__()
        if config.rollout == "team" and team_rollout is None:
            raise ValueError("planner.rollout='team' needs the team's rollout policy (team_rollout)")
        self.simulator = simulator
        self.config = config
        if config.rollout_epsilon > 0 and config.rollout != "team":
            raise ValueError(
                f"planner.rollout_epsilon={config.rollout_epsilon} needs planner.rollout='team' (random rollouts are random already)"
            )
        self.rollout_policy = team_rollout if config.rollout == "team" else None
        if config.rollout_epsilon > 0:
            self.rollout_policy = epsilon_rollout(self.rollout_policy, config.rollout_epsilon, simulator.num_actions)
        self.leaf_value = leaf_value
        self.root_select, self.choose = ROOT_RULES[config.root]
        if generator is None:
            generator = torch.Generator(device=device)
            generator.manual_seed(seed if seed is not None else int(torch.empty((), dtype=torch.int64).random_()))
        self.generator = generator
        self.in_keys = [in_key]
        self.out_keys = [action_key, "root_visits", "root_values"]

    def trees_for(self, batch: int) -> int:
        """Trees per state when ``batch`` states are searched together."""
        return max(1, min(self.config.parallel_batch // max(batch, 1), self.config.playouts // self.config.min_tree_playouts))

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        positions = tensordict.get(self.in_keys[0])
        terminated = tensordict.get("terminated", None)
        if terminated is not None:
            terminated = terminated.reshape(positions.shape[0])
        trees = self.trees_for(positions.shape[0])
        result = uct_search(
            self.simulator, positions, self.config, self.generator, terminated, trees, self.rollout_policy,
            choose=self.choose, leaf_value=self.leaf_value, value_weight=self.config.value_weight,
            root_select=self.root_select,
        )
        tensordict.set(self.out_keys[0], result.action)
        tensordict.set("root_visits", result.visits.to(torch.float32))
        tensordict.set("root_values", result.values.to(torch.float32))
        return tensordict
