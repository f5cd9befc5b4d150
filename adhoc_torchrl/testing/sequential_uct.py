"""Plain sequential UCT: a Python tree, one playout at a time, the simulator
called with batch 1. The oracle the batched search is checked against, and the
baseline of ``bench/planner.py``. Written from the rules in ``planning/search.py``'s
docstring, sharing no code with it.
"""
from __future__ import annotations

import math

import torch


class Node:
    def __init__(self, state: torch.Tensor, reward: float, terminal: bool, num_actions: int):
        self.state = state  # [1, ...]
        self.key = (tuple(state.flatten().tolist()), reward, terminal)
        self.terminal = terminal
        self.visits = [0] * num_actions
        self.value_sums = [0.0] * num_actions
        self.children: list[list[Node]] = [[] for _ in range(num_actions)]

    def select(self, c: float) -> int:
        total = sum(self.visits)
        best, best_score = 0, -math.inf
        for a, (n, v) in enumerate(zip(self.visits, self.value_sums)):
            if n == 0:
                return a
            score = v / n + c * math.sqrt(math.log(total) / n)
            if score > best_score:
                best, best_score = a, score
        return best


def sequential_uct(simulator, root: torch.Tensor, playouts: int, depth: int, c: float, width: int, generator):
    """Search one root state ([...], no batch dim), each playout at most ``depth`` steps
    from the root. Returns (action, visits[A], mean values[A])."""
    num_actions = simulator.num_actions
    tree = Node(root.unsqueeze(0), 0.0, False, num_actions)
    for _ in range(playouts):
        node, path, rollout_from = tree, [], None
        while True:
            a = node.select(c)
            nxt, r, term = simulator.step(node.state, torch.tensor([a]), generator)
            r, term = float(r[0]), bool(term[0])
            path.append((node, a, r))
            key = (tuple(nxt.flatten().tolist()), r, term)
            child = next((k for k in node.children[a] if k.key == key), None)
            if child is not None and not term and len(path) < depth:
                node = child
                continue
            if child is None and len(node.children[a]) < width:
                node.children[a].append(Node(nxt, r, term, num_actions))
            if not term:
                rollout_from = nxt
            break
        ret = 0.0
        if rollout_from is not None:
            state = rollout_from
            for _ in range(depth - len(path)):
                action = torch.randint(num_actions, (1,), generator=generator)
                state, r, term = simulator.step(state, action, generator)
                ret += float(r[0])
                if bool(term[0]):
                    break
        for node, a, r in reversed(path):
            ret += r
            node.visits[a] += 1
            node.value_sums[a] += ret
    visits = tree.visits
    values = [v / n if n else 0.0 for n, v in zip(visits, tree.value_sums)]
    action = max(range(num_actions), key=lambda a: (values[a] if visits[a] else -math.inf, -a))
    return action, visits, values
