"""Sequential halving at the root (``planner.root=halving``): its plan, its rule in a
search, and the policy that plays it."""
import pytest
import torch
from tensordict import TensorDict

from adhoc_torchrl.envs.rules import sample_start_positions
from adhoc_torchrl.envs.teams import greedy
from adhoc_torchrl.planning.action_selection import best_of_most_visited, halving_schedule, sequential_halving
from adhoc_torchrl.planning.policy import MCTSPolicy
from adhoc_torchrl.planning.search import uct_search
from adhoc_torchrl.planning.simulators import plastic_simulator
from adhoc_torchrl.planning.types import PlannerConfig, SearchConfig
from adhoc_torchrl.testing.tabular_mdps import bandit


def _halve(means: list[float], playouts: int) -> list[int]:
    """The visits ``sequential_halving`` gives each action of a noiseless bandit."""
    means_t = torch.tensor([means], dtype=torch.float64)
    visits = torch.zeros_like(means_t)
    for p in range(playouts):
        action = int(sequential_halving(visits, means_t * visits, torch.tensor([playouts])))
        assert visits[0, action] == halving_schedule(len(means), playouts)[p]  # the plan's count, not a fallback
        visits[0, action] += 1
    return visits[0].long().tolist()


@pytest.mark.parametrize("actions,playouts,expected", [
    (4, 100, [38, 38, 12, 12]),  # two phases: 12 rounds over four, then rounds over the best two
    (4, 8, [3, 3, 1, 1]),  # a thesis tree under root parallelism
    (5, 100, [41, 41, 6, 6, 6]),  # three phases planned: five race, then two (never fewer)
    (4, 3, [1, 1, 1, 0]),  # fewer playouts than actions: the first round, unfinished
    (2, 9, [5, 4]),
])
def test_the_plan_races_every_action_then_keeps_the_better_half(actions, playouts, expected):
    means = [-float(a) for a in range(actions)]  # action 0 best
    assert _halve(means, playouts) == expected
    if playouts < actions:
        return  # the first round, unfinished, knows nothing yet: it goes in index order
    order = torch.randperm(actions, generator=torch.Generator().manual_seed(actions)).tolist()
    shuffled = _halve([means[i] for i in order], playouts)
    assert [shuffled[order.index(i)] for i in range(actions)] == expected  # visits follow the ranking, not the index


@pytest.mark.parametrize("actions", [2, 3, 4, 5, 8])
@pytest.mark.parametrize("playouts", [1, 7, 50, 1000])
def test_the_plan_spends_the_budget_and_never_revisits_a_dropped_action(actions, playouts):
    plan = halving_schedule(actions, playouts)
    assert len(plan) == playouts and plan[0] == 0
    assert all(later >= earlier for earlier, later in zip(plan, plan[1:]))  # rounds of rising counts
    racing = [plan.count(k) for k in range(max(plan) + 1)]  # actions visited for the (k + 1)-th time
    assert racing[0] == min(actions, playouts)
    assert all(later <= earlier for earlier, later in zip(racing, racing[1:]))


def test_search_with_halving_spends_its_playouts_on_the_better_actions():
    mdp = bandit([-2.0, -1.0, -1.5, -3.0], spread=1.0)
    roots = torch.zeros(400, 1, dtype=torch.long)
    result = uct_search(mdp, roots, SearchConfig(playouts=100), torch.Generator().manual_seed(0),
                        root_select=sequential_halving, choose=best_of_most_visited)
    assert sorted(result.visits[0].tolist()) == [12, 12, 38, 38] and result.visits.sum(-1).eq(100).all()
    assert result.visits.gather(1, result.action[:, None]).squeeze(1).eq(38).all()  # played: a finalist
    finalists = (result.visits == 38).float().mean(0)  # [A] how often each action reaches the final
    # about [0.15, 0.99, 0.85, 0.0] over 400 roots (seeds 0-7); keeping the worse half would invert it
    assert finalists[1] > 0.95 and 0.7 < finalists[2] < 0.95 and finalists[3] < 0.05
    assert result.action.eq(1).float().mean() > 0.93  # about 0.98: the best against -1.5, 38 returns each


def test_policy_plays_sequential_halving_with_root_parallelism():
    positions = sample_start_positions(3, 5, torch.Generator().manual_seed(0))
    config = PlannerConfig(playouts=64, parallel_batch=12, min_tree_playouts=8, root="halving")
    policy = MCTSPolicy(plastic_simulator(greedy, 5), config, seed=0)
    assert policy.trees_for(3) == 4  # 4 trees of 16 per state: [6, 6, 2, 2] each, summed
    out = policy(TensorDict(positions=positions, batch_size=[3]))
    assert out["root_visits"].sum(-1).eq(64).all()
    visits, values = out["root_visits"], out["root_values"]
    assert torch.equal(out["action"], best_of_most_visited(visits, values))
    same = MCTSPolicy(plastic_simulator(greedy, 5), config, seed=0)(TensorDict(positions=positions, batch_size=[3]))
    assert torch.equal(same["action"], out["action"]) and torch.equal(same["root_values"], values)


def test_unknown_root_rule_is_refused():
    with pytest.raises(ValueError, match="root"):
        PlannerConfig(root="gumbel")
