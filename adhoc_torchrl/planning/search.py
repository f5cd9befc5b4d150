"""Batched UCT (thesis §2.4.1) over a ``Simulator``: many roots searched at once.

Every root's tree lives in preallocated tensors ``[trees, nodes, ...]``; one
playout advances all trees together, so every simulated step is one batched
simulator call. Python loops run over playouts, over the levels of one descent
and over rollout steps, never over nodes or trees.

The rules, shared with the sequential oracle in the tests:

- Decision nodes hold a state. At a node, the action is
  ``argmax_a Q(a) + c * sqrt(ln N / n(a))`` (Q the mean return of the playouts
  that took ``a`` there, ``n(a)`` their count, ``N = sum_a n(a)``); unvisited
  actions come first; ties go to the lowest action index.
- Below each (node, action) a chance node keeps up to ``width`` distinct
  sampled outcomes (next state, reward, termination), each a decision node.
  A playout samples one step from the simulator: a known outcome is stepped
  into (and the descent goes on, unless it is terminal); a new outcome becomes a
  new node while the width lasts, and ends the descent; a new outcome beyond the
  width ends the descent without entering the tree, so the returns below a full
  chance node stay samples of the true outcome distribution.
- A playout takes at most ``depth`` steps counted from the root: the descent
  stops at that depth, and from where it ended (unless terminal) a rollout
  goes on to that depth, stopping at termination. Rollout actions are
  uniformly random (the thesis), or drawn from a ``rollout_policy``
  ``(states, generator) -> actions``. (The horizon is fixed, rather than a
  fixed rollout length after the tree, so that every root action's mean is
  an estimate of the same ``depth``-step return: with -1 per step, a longer
  playout would otherwise look worse only for being longer.)
- The return of a playout from a node is the undiscounted sum of its rewards
  from there on; it is added to every (node, action) on the path.
- The action played is the root action with the best mean return (ties: lowest
  index). A root marked terminal is not searched: its visits and values are zero
  and its action is 0.

Root parallelism (for few roots, as in training with one env): each root is
copied into ``trees`` independent trees that share its playouts; their root
statistics are summed before the action is chosen.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import torch

from adhoc_torchrl.planning.simulators import Simulator


RolloutPolicy = Callable[[torch.Tensor, "torch.Generator | None"], torch.Tensor]


@dataclass(frozen=True)
class SearchConfig:
    """UCT settings; defaults are the thesis's (§5.3): 1000 playouts, depth 10, c = 10."""

    playouts: int = 1000
    depth: int = 10  # steps per playout from the root: the descent, then a rollout
    c: float = 10.0  # exploration constant
    width: int = 8  # distinct outcomes kept below one (node, action)

    def __post_init__(self):
        for name in ("playouts", "depth", "width"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name}={value!r} is invalid: must be an integer >= 1")
        if not self.c >= 0:
            raise ValueError(f"c={self.c!r} is invalid: the exploration constant must be >= 0")


@dataclass
class SearchResult:
    action: torch.Tensor  # [B] long, the root action with the best mean return
    visits: torch.Tensor  # [B, A] playouts through each root action
    values: torch.Tensor  # [B, A] their mean return (0 where unvisited)


def uct_select(visits: torch.Tensor, value_sums: torch.Tensor, c: float) -> torch.Tensor:
    """The UCT action at each node: [M, A] visit counts and return sums -> [M] long."""
    total = visits.sum(-1, keepdim=True)
    n = visits.clamp(min=1)
    score = value_sums / n + c * torch.sqrt(torch.log(total.clamp(min=1)) / n)
    return score.masked_fill(visits == 0, float("inf")).argmax(-1)  # argmax: first maximum


class _Forest:
    """The search trees of one call as flat tensors: node ``tree * nodes + i`` is
    node ``i`` of ``tree`` (flat indices, because ``index_select`` on them is
    far cheaper than two-dimensional advanced indexing)."""

    def __init__(self, roots: torch.Tensor, nodes: int, num_actions: int, width: int):
        trees, features = roots.shape  # roots flattened to [T, F]
        device = roots.device
        self.nodes, self.num_actions, self.width = nodes, num_actions, width
        self.root = torch.arange(trees, device=device) * nodes  # [T] flat id of each root
        self.state = roots.new_zeros(trees * nodes, features)
        self.state[self.root] = roots
        self.reward = torch.zeros(trees * nodes, device=device)  # of the step into the node
        self.terminal = torch.zeros(trees * nodes, dtype=torch.bool, device=device)
        self.child = torch.full((trees * nodes * num_actions, width), -1, dtype=torch.long, device=device)
        self.visits = torch.zeros(trees * nodes * num_actions, dtype=torch.float64, device=device)
        self.value_sums = torch.zeros_like(self.visits)
        self.size = torch.ones(trees, dtype=torch.long, device=device)  # nodes in use per tree

    def stats(self, node: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Visit counts and return sums of the actions at flat ``node`` [M] -> [M, A] each."""
        return (
            self.visits.view(-1, self.num_actions).index_select(0, node),
            self.value_sums.view(-1, self.num_actions).index_select(0, node),
        )

    def root_stats(self) -> tuple[torch.Tensor, torch.Tensor]:
        return self.stats(self.root)


def _playout(
    forest: _Forest,
    simulator: Simulator,
    rows: torch.Tensor,
    state_shape: torch.Size,
    config: SearchConfig,
    generator: torch.Generator | None,
    rollout_policy: RolloutPolicy | None = None,
) -> None:
    """One playout in each tree of ``rows`` ([M] tree indices): descend, expand, roll out, back up."""
    trees, device = forest.size.shape[0], forest.state.device
    node = forest.root[rows]  # [M] flat ids
    prefix = torch.zeros(trees, dtype=torch.float64, device=device)  # rewards so far on each path
    leaf = forest.state.new_zeros(trees, forest.state.shape[1])  # where rollouts start
    left = torch.zeros(trees, dtype=torch.long, device=device)  # rollout steps left to each leaf
    path: list[tuple[torch.Tensor, torch.Tensor]] = []  # (flat (node, action) ids, return before)

    for level in range(1, config.depth + 1):  # the descent's steps so far, this one included
        if not rows.numel():
            break
        m = rows.numel()
        action = uct_select(*forest.stats(node), config.c)
        next_state, reward, terminated = simulator.step(
            forest.state.index_select(0, node).view(m, *state_shape), action, generator
        )
        next_state = next_state.reshape(m, -1)  # [M, F]
        edge = node * forest.num_actions + action  # [M] flat (node, action) ids
        path.append((edge, prefix[rows]))
        prefix[rows] += reward.to(torch.float64)

        kids = forest.child.index_select(0, edge)  # [M, W] flat ids, -1 = empty slot
        known = kids >= 0
        at = kids.clamp(min=0).view(-1)
        same = (
            known
            & (forest.state.index_select(0, at).view(m, -1, next_state.shape[1]) == next_state.unsqueeze(1)).all(-1)
            & (forest.reward.index_select(0, at).view(m, -1) == reward.unsqueeze(1))
            & (forest.terminal.index_select(0, at).view(m, -1) == terminated.unsqueeze(1))
        )  # [M, W]: at most one outcome matches
        matched = same.any(-1)
        onward = kids.gather(1, same.to(torch.uint8).argmax(-1, keepdim=True)).squeeze(1)

        free = ~known
        new = ~matched & free.any(-1)
        if new.any():
            grow = rows[new]
            fresh = forest.root[grow] + forest.size[grow]
            forest.size[grow] += 1
            forest.state[fresh] = next_state[new]
            forest.reward[fresh] = reward[new]
            forest.terminal[fresh] = terminated[new]
            forest.child[edge[new], free.to(torch.uint8).argmax(-1)[new]] = fresh

        go_on = matched & ~terminated & (level < config.depth)
        stop = ~go_on
        leaf[rows[stop]] = next_state[stop]
        left[rows[stop]] = (~terminated[stop]).long() * (config.depth - level)
        rows, node = rows[go_on], onward[go_on]

    total = prefix + _rollout(simulator, leaf, left, state_shape, generator, rollout_policy)
    edge, before = (torch.cat(parts) for parts in zip(*path))
    tree = edge // (forest.nodes * forest.num_actions)
    # a path visits each (tree, node) once, so these flat ids are distinct
    forest.visits.index_add_(0, edge, torch.ones_like(before))
    forest.value_sums.index_add_(0, edge, total[tree] - before)


def _rollout(
    simulator: Simulator,
    start: torch.Tensor,
    steps: torch.Tensor,
    state_shape: torch.Size,
    generator: torch.Generator | None,
    rollout_policy: RolloutPolicy | None = None,
) -> torch.Tensor:
    """Sum of rewards of up to ``steps`` ([T] long) steps from each ``start`` ([T, F]),
    the actions uniformly random or ``rollout_policy``'s."""
    returns = torch.zeros(start.shape[0], dtype=torch.float64, device=start.device)
    rows = (steps > 0).nonzero().squeeze(1)
    state, steps = start[rows].view(-1, *state_shape), steps[rows]
    taken = 0
    while rows.numel():
        if rollout_policy is None:
            action = torch.randint(simulator.num_actions, (rows.numel(),), generator=generator, device=start.device)
        else:
            action = rollout_policy(state, generator)
        state, reward, terminated = simulator.step(state, action, generator)
        returns[rows] += reward.to(torch.float64)
        taken += 1
        go_on = ~terminated & (steps > taken)
        if not go_on.all():
            rows, state, steps = rows[go_on], state[go_on], steps[go_on]
    return returns


def uct_search(
    simulator: Simulator,
    roots: torch.Tensor,
    config: SearchConfig = SearchConfig(),
    generator: torch.Generator | None = None,
    terminal: torch.Tensor | None = None,
    trees: int = 1,
    rollout_policy: RolloutPolicy | None = None,
) -> SearchResult:
    """Search every root of ``roots`` ([B, ...], the simulator's state layout) with UCT.

    ``terminal`` ([B] bool, optional) marks roots that are already terminal.
    ``trees`` > 1 searches each root in that many trees sharing its
    ``config.playouts`` (root parallelism); at most one tree per playout.
    ``rollout_policy`` picks the rollout actions (default: uniformly random).

    The search runs under ``torch.inference_mode`` (thousands of small ops, each
    cheaper without autograd's bookkeeping); the results are copied out of it, so
    they are ordinary tensors a training step may use.
    """
    if isinstance(trees, bool) or not isinstance(trees, int) or trees < 1:
        raise ValueError(f"trees={trees!r} is invalid: must be an integer >= 1")
    with torch.inference_mode():
        result = _search(simulator, roots, config, generator, terminal, min(trees, config.playouts), rollout_policy)
    return SearchResult(action=result.action.clone(), visits=result.visits.clone(), values=result.values.clone())


def _search(simulator, roots, config, generator, terminal, trees, rollout_policy) -> SearchResult:
    """``uct_search``'s body, its arguments checked."""
    batch, state_shape = roots.shape[0], roots.shape[1:]
    if terminal is None:
        terminal = torch.zeros(batch, dtype=torch.bool, device=roots.device)

    # [B, ...] -> [B * trees, F]: the copies of root b are rows b * trees .. b * trees + trees - 1
    flat = roots.reshape(batch, -1).repeat_interleave(trees, dim=0)
    budget = torch.full((trees,), config.playouts // trees, dtype=torch.long, device=roots.device)
    budget[: config.playouts % trees] += 1  # the copies of one root share exactly `playouts`
    budget = budget.repeat(batch).masked_fill(terminal.repeat_interleave(trees), 0)  # [B * trees]
    most = int(budget.max()) if budget.numel() else 0
    forest = _Forest(flat, most + 1, simulator.num_actions, config.width)  # one new node per playout

    for p in range(most):
        rows = (budget > p).nonzero().squeeze(1)
        _playout(forest, simulator, rows, state_shape, config, generator, rollout_policy)

    visits, value_sums = forest.root_stats()  # [B * trees, A]
    visits = visits.view(batch, trees, -1).sum(1)  # [B, A]
    value_sums = value_sums.view(batch, trees, -1).sum(1)
    values = torch.where(visits > 0, value_sums / visits.clamp(min=1), 0.0)
    action = values.masked_fill(visits == 0, float("-inf")).argmax(-1)
    return SearchResult(action=action, visits=visits, values=values)
