"""The search state: every tree of one search in preallocated flat tensors.

Node ``i`` of tree ``t`` is flat node ``t * nodes + i``, and its action ``a``
is flat edge ``node * num_actions + a``: ``index_select`` on flat ids is far
cheaper than two-dimensional advanced indexing at these sizes.
"""
from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass
class Tree:
    """T trees of ``nodes`` node slots each; ``A = num_actions``, ``W = width``, ``F``
    the flattened state size."""

    nodes: int  # node slots per tree: one per playout, and the root
    num_actions: int
    width: int  # distinct sampled outcomes kept below one edge
    root: torch.Tensor  # [T] long, flat id of each tree's root
    state: torch.Tensor  # [T * nodes, F] each node's state
    reward: torch.Tensor  # [T * nodes] float, reward of the step into the node
    terminal: torch.Tensor  # [T * nodes] bool, whether that step ended the episode
    child: torch.Tensor  # [T * nodes * A, W] long, each edge's outcome nodes, -1 = empty slot
    visits: torch.Tensor  # [T * nodes * A] float64, playouts through each edge
    value_sums: torch.Tensor  # [T * nodes * A] float64, their summed returns from the node on
    size: torch.Tensor  # [T] long, node slots in use per tree

    @classmethod
    def empty(cls, roots: torch.Tensor, nodes: int, num_actions: int, width: int) -> "Tree":
        """Trees holding only their roots ([T, F] states)."""
        trees, features = roots.shape
        device = roots.device
        root = torch.arange(trees, device=device) * nodes
        state = roots.new_zeros(trees * nodes, features)
        state[root] = roots
        edges = trees * nodes * num_actions
        return cls(
            nodes=nodes,
            num_actions=num_actions,
            width=width,
            root=root,
            state=state,
            reward=torch.zeros(trees * nodes, device=device),
            terminal=torch.zeros(trees * nodes, dtype=torch.bool, device=device),
            child=torch.full((edges, width), -1, dtype=torch.long, device=device),
            visits=torch.zeros(edges, dtype=torch.float64, device=device),
            value_sums=torch.zeros(edges, dtype=torch.float64, device=device),
            size=torch.ones(trees, dtype=torch.long, device=device),
        )

    def stats(self, node: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Visit counts and return sums of the edges of flat ``node`` [M] -> [M, A] each."""
        return (
            self.visits.view(-1, self.num_actions).index_select(0, node),
            self.value_sums.view(-1, self.num_actions).index_select(0, node),
        )

    def summary(self) -> tuple[torch.Tensor, torch.Tensor]:
        """The roots' statistics: visits and return sums per root action, [T, A] each."""
        return self.stats(self.root)
