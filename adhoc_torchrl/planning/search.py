"""Batched UCT (thesis §2.4.1) over a ``Simulator``: many roots searched at once.

Every root's tree lives in preallocated tensors (``tree.Tree``); one playout
advances all trees together, so every simulated step is one batched simulator
call. A playout is four functions, each over every tree it concerns:
``descend`` (select and simulate, level by level, with ``expand`` placing
each sampled outcome in the tree), ``rollout`` and ``backup``. Python loops
run over playouts, over the levels of one descent and over rollout steps,
never over nodes or trees. The selection rule and the root choice are
functions handed in (``action_selection``: UCT and the best mean by default).

The rules, shared with the sequential oracle in the tests:

- Decision nodes hold a state. At a node, the action is
  ``argmax_a Q(a) + c * sqrt(ln N / n(a))`` (Q the mean return of the playouts
  that took ``a`` there, ``n(a)`` their count, ``N = sum_a n(a)``); unvisited
  actions come first; ties go to the lowest action index (``uct_select``).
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
  ``(states, generator) -> actions``; a ``leaf_value``, the expected return
  of those steps, may be mixed in or take the rollout's place. (The horizon
  is fixed, rather than a fixed rollout length after the tree, so that every
  root action's mean is an estimate of the same ``depth``-step return: with
  -1 per step, a longer playout would otherwise look worse only for being
  longer.)
- The return of a playout from a node is the undiscounted sum of its rewards
  from there on; it is added to every (node, action) on the path.
- The action played is the root action with the best mean return (ties: lowest
  index; ``best_mean``). A ``root_select`` rule may take UCT's place at the root
  alone (``sequential_halving``, played with ``best_of_most_visited``). A root
  marked terminal is not searched: its visits and values are zero and its
  action is 0.

Root parallelism (for few roots, as in training with one env): each root is
copied into ``trees`` independent trees that share its playouts; their root
statistics are summed before the action is chosen.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import partial

import torch

from adhoc_torchrl.planning.action_selection import best_mean, uct_select
from adhoc_torchrl.planning.tree import Tree
from adhoc_torchrl.planning.types import (
    LeafValue, RolloutPolicy, RootChoice, RootSelection, SearchConfig, SearchResult, SelectionRule, Simulator,
)


@dataclass
class Descent:
    """What the descents of one playout leave for its rollouts and backup, per tree [T]."""

    edges: list[torch.Tensor]  # per level, the flat edges taken ([M] each)
    before: list[torch.Tensor]  # per level, each path's reward sum before that edge
    prefix: torch.Tensor  # [T] float64, reward sum along each path
    leaf: torch.Tensor  # [T, F] where each rollout starts
    left: torch.Tensor  # [T] long, rollout steps left to each leaf (0: none)


def descend(
    tree: Tree,
    simulator: Simulator,
    rows: torch.Tensor,
    state_shape: torch.Size,
    config: SearchConfig,
    generator: torch.Generator | None,
    select: SelectionRule,
    root_select: RootSelection | None = None,
    budget: torch.Tensor | None = None,
) -> Descent:
    """From the roots of the trees ``rows`` ([M] tree indices), select and simulate one
    step per level, until a new or terminal outcome, a full edge or the depth. At the
    root, ``root_select`` picks (given every tree's playout ``budget``) where it is given."""
    trees, device = tree.size.shape[0], tree.state.device
    node = tree.root[rows]  # [M] flat ids
    descent = Descent(
        edges=[],
        before=[],
        prefix=torch.zeros(trees, dtype=torch.float64, device=device),
        leaf=tree.state.new_zeros(trees, tree.state.shape[1]),
        left=torch.zeros(trees, dtype=torch.long, device=device),
    )
    for level in range(1, config.depth + 1):  # the descent's steps so far, this one included
        if not rows.numel():
            break
        m = rows.numel()
        if level == 1 and root_select is not None:
            action = root_select(*tree.stats(node), budget[rows])
        else:
            action = select(*tree.stats(node), config.c)
        next_state, reward, terminated = simulator.step(
            tree.state.index_select(0, node).view(m, *state_shape), action, generator
        )
        next_state = next_state.reshape(m, -1)  # [M, F]
        edge = node * tree.num_actions + action  # [M] flat edge ids
        descent.edges.append(edge)
        descent.before.append(descent.prefix[rows])
        descent.prefix[rows] += reward.to(torch.float64)
        onward, matched = expand(tree, rows, edge, next_state, reward, terminated)
        go_on = matched & ~terminated & (level < config.depth)
        stop = ~go_on
        descent.leaf[rows[stop]] = next_state[stop]
        descent.left[rows[stop]] = (~terminated[stop]).long() * (config.depth - level)
        rows, node = rows[go_on], onward[go_on]
    return descent


def expand(
    tree: Tree,
    rows: torch.Tensor,
    edge: torch.Tensor,
    next_state: torch.Tensor,
    reward: torch.Tensor,
    terminated: torch.Tensor,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Place each sampled outcome ([M] rows of trees ``rows`` below ``edge``) in the tree:
    (the node it already is, whether it was known) -> ([M] flat ids, [M] bool). An
    unknown outcome becomes a new node while the edge has a free slot."""
    m = rows.numel()
    kids = tree.child.index_select(0, edge)  # [M, W] flat ids, -1 = empty slot
    known = kids >= 0
    at = kids.clamp(min=0).view(-1)
    same = (
        known
        & (tree.state.index_select(0, at).view(m, -1, next_state.shape[1]) == next_state.unsqueeze(1)).all(-1)
        & (tree.reward.index_select(0, at).view(m, -1) == reward.unsqueeze(1))
        & (tree.terminal.index_select(0, at).view(m, -1) == terminated.unsqueeze(1))
    )  # [M, W]: at most one outcome matches
    matched = same.any(-1)
    onward = kids.gather(1, same.to(torch.uint8).argmax(-1, keepdim=True)).squeeze(1)

    free = ~known
    new = ~matched & free.any(-1)
    if new.any():
        grow = rows[new]
        fresh = tree.root[grow] + tree.size[grow]
        tree.size[grow] += 1
        tree.state[fresh] = next_state[new]
        tree.reward[fresh] = reward[new]
        tree.terminal[fresh] = terminated[new]
        tree.child[edge[new], free.to(torch.uint8).argmax(-1)[new]] = fresh
    return onward, matched


def rollout(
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


def _mixed_move(policy: RolloutPolicy, epsilon: float, num_actions: int, positions: torch.Tensor, generator) -> torch.Tensor:
    action = policy(positions, generator)
    uniform = torch.randint(num_actions, action.shape, generator=generator, device=action.device)
    return torch.where(torch.rand(action.shape, generator=generator, device=action.device) < epsilon, uniform, action)


def epsilon_rollout(policy: RolloutPolicy, epsilon: float, num_actions: int) -> RolloutPolicy:
    """``policy``'s move, or with chance ``epsilon`` a uniformly random one: rollouts
    that mostly follow the team's way while a wrong model of it cannot hold every step."""
    return partial(_mixed_move, policy, float(epsilon), int(num_actions))


def backup(tree: Tree, descent: Descent, returns: torch.Tensor) -> None:
    """Add each playout's return ([T], from its root) to every edge on its path, as
    the return from that edge's node on."""
    edge, before = torch.cat(descent.edges), torch.cat(descent.before)
    owner = edge // (tree.nodes * tree.num_actions)
    # a path visits each (tree, node) once, so these flat ids are distinct
    tree.visits.index_add_(0, edge, torch.ones_like(before))
    tree.value_sums.index_add_(0, edge, returns[owner] - before)


def uct_search(
    simulator: Simulator,
    roots: torch.Tensor,
    config: SearchConfig = SearchConfig(),
    generator: torch.Generator | None = None,
    terminal: torch.Tensor | None = None,
    trees: int = 1,
    rollout_policy: RolloutPolicy | None = None,
    select: SelectionRule = uct_select,
    choose: RootChoice = best_mean,
    leaf_value: LeafValue | None = None,
    value_weight: float = 1.0,
    root_select: RootSelection | None = None,
) -> SearchResult:
    """Search every root of ``roots`` ([B, ...], the simulator's state layout) with UCT.

    ``terminal`` ([B] bool, optional) marks roots that are already terminal.
    ``trees`` > 1 searches each root in that many trees sharing its
    ``config.playouts`` (root parallelism); at most one tree per playout.
    ``rollout_policy`` picks the rollout actions (default: uniformly random);
    ``select`` the action at a decision node, ``root_select`` (optional) the one at
    the root, ``choose`` the action played.
    ``leaf_value`` (optional) scores what lies past the tree: a playout's return is
    its rewards in the tree plus ``value_weight`` times ``leaf_value(leaf,
    steps_left)``, the expected return of the steps a rollout would have taken
    from where the descent ended, plus ``1 - value_weight`` times that rollout's
    return (AlphaGo's mixed leaf evaluation; with weight 1 no rollout is run).

    The search runs under ``torch.inference_mode`` (thousands of small ops, each
    cheaper without autograd's bookkeeping); the results are copied out of it, so
    they are ordinary tensors a training step may use.
    """
    if isinstance(trees, bool) or not isinstance(trees, int) or trees < 1:
        raise ValueError(f"trees={trees!r} is invalid: must be an integer >= 1")
    with torch.inference_mode():
        result = _search(
            simulator, roots, config, generator, terminal, min(trees, config.playouts), rollout_policy, select, choose,
            leaf_value, value_weight, root_select,
        )
    return SearchResult(action=result.action.clone(), visits=result.visits.clone(), values=result.values.clone())


def _search(simulator, roots, config, generator, terminal, trees, rollout_policy, select, choose, leaf_value,
            value_weight, root_select) -> SearchResult:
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
    tree = Tree.empty(flat, most + 1, simulator.num_actions, config.width)  # one new node per playout

    for p in range(most):
        rows = (budget > p).nonzero().squeeze(1)
        descent = descend(tree, simulator, rows, state_shape, config, generator, select, root_select, budget)
        returns = descent.prefix
        if leaf_value is None or value_weight < 1:
            rolled = rollout(simulator, descent.leaf, descent.left, state_shape, generator, rollout_policy)
            returns += rolled if leaf_value is None else (1 - value_weight) * rolled
        if leaf_value is not None:
            go_on = rows[descent.left[rows] > 0]  # the playouts that go on past the tree
            if go_on.numel():
                value = leaf_value(descent.leaf[go_on].view(-1, *state_shape), descent.left[go_on]).to(torch.float64)
                returns[go_on] += value_weight * value
        backup(tree, descent, returns)

    visits, value_sums = tree.summary()  # [B * trees, A]
    visits = visits.view(batch, trees, -1).sum(1)  # [B, A]
    value_sums = value_sums.view(batch, trees, -1).sum(1)
    values = torch.where(visits > 0, value_sums / visits.clamp(min=1), 0.0)
    return SearchResult(action=choose(visits, values), visits=visits, values=values)
