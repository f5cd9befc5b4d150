import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from adhoc_torchrl.testing.tabular_mdps import BACK, FORWARD, SAFE, gamble, race
from adhoc_torchrl.testing.sequential_uct import Node, sequential_uct

from adhoc_torchrl.planning.action_selection import uct_select
from adhoc_torchrl.planning.search import epsilon_rollout, rollout, uct_search
from adhoc_torchrl.planning.types import SearchConfig
from adhoc_torchrl.planning.simulators import plastic_simulator
from adhoc_torchrl.envs.teams import greedy
from adhoc_torchrl.envs.rules import sample_start_positions


def _gen(seed: int) -> torch.Generator:
    return torch.Generator().manual_seed(seed)


def _roots(batch: int) -> torch.Tensor:
    return torch.zeros(batch, 1, dtype=torch.long)  # state 0 of a tabular MDP


def _formula(visits, sums, c):
    """UCT by hand: unvisited first (lowest index), then the first maximum of the formula."""
    node = Node(torch.zeros(1, 1), 0.0, False, len(visits))
    node.visits, node.value_sums = list(visits), list(sums)
    return node.select(c)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.tuples(st.integers(0, 3), st.integers(-6, 0)), min_size=4, max_size=4),
    st.sampled_from([0.0, 0.5, 1.0, 10.0]),
)
def test_uct_choice_is_the_formula(stats, c):
    visits = [float(n) for n, _ in stats]
    sums = [float(n * v) for n, v in stats]  # whole mean values: ties are common
    chosen = uct_select(torch.tensor([visits], dtype=torch.float64), torch.tensor([sums], dtype=torch.float64), c)
    assert int(chosen) == _formula(visits, sums, c)


def test_uct_choice_unvisited_first_and_ties_in_index_order():
    visits = torch.tensor([[3.0, 0.0, 5.0, 0.0], [2.0, 2.0, 2.0, 2.0], [1.0, 4.0, 1.0, 4.0]], dtype=torch.float64)
    sums = torch.tensor([[0.0, 0.0, 0.0, 0.0], [-2.0, -2.0, -2.0, -2.0], [-1.0, -4.0, -1.0, -4.0]], dtype=torch.float64)
    assert uct_select(visits, sums, 1.0).tolist() == [1, 0, 0]
    # Worked by hand, c = 1, N = 25, ln 25 = 3.219: action 0 scores -0.9 + sqrt(3.219 / 20)
    # = -0.50, action 1 scores -1.0 + sqrt(3.219 / 5) = -0.20; with c = 0.1 the means
    # decide: -0.86 against -0.92.
    visits, sums = torch.tensor([[20.0, 5.0]], dtype=torch.float64), torch.tensor([[-18.0, -5.0]], dtype=torch.float64)
    assert int(uct_select(visits, sums, 1.0)) == 1
    assert int(uct_select(visits, sums, 0.1)) == 0


@pytest.mark.parametrize("width", [1, 8])
@pytest.mark.parametrize("mdp", [race(), race(slip=0.3), gamble()], ids=["chain", "slippery", "gamble"])
def test_batch_one_is_the_sequential_oracle_exactly(mdp, width):
    config = SearchConfig(playouts=150, depth=3, c=2.0, width=width)
    result = uct_search(mdp, _roots(1), config, _gen(7))
    action, visits, values = sequential_uct(mdp, _roots(1)[0], 150, 3, 2.0, width, _gen(7))
    assert result.visits[0].tolist() == visits
    assert result.values[0].tolist() == pytest.approx(values, abs=1e-12)
    assert int(result.action) == action


@pytest.mark.parametrize("prey_can_stay", [False, True])
def test_pursuit_batch_one_is_the_sequential_oracle_exactly(prey_can_stay):
    sim = plastic_simulator(greedy, 5, prey_can_stay)
    root = sample_start_positions(1, 5, _gen(3))
    result = uct_search(sim, root, SearchConfig(playouts=40, width=2), _gen(11))
    action, visits, values = sequential_uct(sim, root[0], 40, 10, 10.0, 2, _gen(11))
    assert result.visits[0].tolist() == visits
    assert result.values[0].tolist() == pytest.approx(values, abs=1e-12)
    assert int(result.action) == action


def test_batched_agrees_with_sequential_oracle_within_sampling_error():
    mdp, runs, config = race(slip=0.3), 64, SearchConfig(playouts=30, depth=3, c=2.0)
    batched = uct_search(mdp, _roots(runs), config, _gen(0)).values  # [runs, 2]
    g = _gen(1)
    oracle = torch.tensor(
        [sequential_uct(mdp, _roots(1)[0], 30, 3, 2.0, config.width, g)[2] for _ in range(runs)],
        dtype=torch.float64,
    )
    se = torch.sqrt(batched.var(0) / runs + oracle.var(0) / runs)
    assert ((batched.mean(0) - oracle.mean(0)).abs() <= 4 * se + 1e-9).all()


@pytest.mark.slow
def test_values_with_a_random_transition_converge_to_the_truth():
    mdp = gamble()
    truth = mdp.q_values()
    errors = []
    for playouts in (10, 100, 1000):
        result = uct_search(mdp, _roots(16), SearchConfig(playouts=playouts), _gen(0))
        errors.append((result.values - truth).abs().mean(0))  # [2], mean over 16 roots
    assert (errors[2] < errors[1]).all() and (errors[1] < errors[0]).all()
    assert (errors[2] < 0.15).all()
    assert (result.action == SAFE).all()


@pytest.mark.parametrize("slip, tolerance", [(0.0, 0.05), (0.3, 0.25)], ids=["deterministic", "slippery"])
def test_chain_value_of_the_best_action_converges(slip, tolerance):
    mdp, depth = race(slip=slip), 3
    best = mdp.q_values(horizon=depth)[FORWARD]  # a playout's horizon is `depth` steps from the root
    errors = []
    for playouts in (10, 100, 1000):
        result = uct_search(mdp, _roots(16), SearchConfig(playouts=playouts, depth=depth, c=2.0), _gen(0))
        errors.append(float((result.values[:, FORWARD] - best).abs().mean()))
        assert result.visits.sum(-1).eq(playouts).all()
    assert errors[2] < errors[1] < errors[0] and errors[2] < tolerance
    assert (result.action == FORWARD).all() and (result.values[:, BACK] < result.values[:, FORWARD]).all()


@pytest.mark.parametrize("trees", [1, 4])
def test_every_playout_lasts_depth_steps_from_the_root(trees):
    # A goal 12 cells away: no playout of 4 steps reaches it, so each one returns exactly -4,
    # however deep the (deterministic, so soon deep) tree has grown on its path.
    mdp, depth = race(length=12, deadline=30), 4
    result = uct_search(mdp, _roots(2), SearchConfig(playouts=200, depth=depth, c=2.0), _gen(0), trees=trees)
    assert result.values.eq(-depth).all() and result.visits.sum(-1).eq(200).all()
    _, visits, values = sequential_uct(mdp, _roots(1)[0], 200, depth, 2.0, 8, _gen(0))
    assert values == [-depth, -depth] and sum(visits) == 200


def test_same_seed_same_result_and_seeds_matter():
    sim = plastic_simulator(greedy, 10)
    roots = sample_start_positions(8, 10, _gen(0))
    config = SearchConfig(playouts=30)
    first, again, other = (uct_search(sim, roots, config, _gen(s)) for s in (5, 5, 6))
    assert torch.equal(first.action, again.action) and torch.equal(first.values, again.values)
    assert torch.equal(first.visits, again.visits)
    assert not torch.equal(first.values, other.values)


def test_selection_rule_and_root_choice_are_pluggable():
    mdp = gamble()

    def always_last(visits, value_sums, c):
        return torch.full((visits.shape[0],), visits.shape[1] - 1, dtype=torch.long)

    def most_visited(visits, values):
        return visits.argmax(-1)

    forced = uct_search(mdp, _roots(2), SearchConfig(playouts=30), _gen(0), select=always_last)
    assert forced.visits[:, -1].eq(30).all() and forced.visits[:, :-1].eq(0).all()
    assert forced.action.eq(mdp.num_actions - 1).all()
    default = uct_search(mdp, _roots(2), SearchConfig(playouts=30), _gen(0))
    chosen = uct_search(mdp, _roots(2), SearchConfig(playouts=30), _gen(0), choose=most_visited)
    assert torch.equal(chosen.visits, default.visits) and torch.equal(chosen.action, default.visits.argmax(-1))


def test_root_parallelism_shares_the_playouts():
    mdp = gamble()
    result = uct_search(mdp, _roots(3), SearchConfig(playouts=50), _gen(0), trees=4)
    assert result.visits.sum(-1).tolist() == [50, 50, 50]
    capped = uct_search(mdp, _roots(2), SearchConfig(playouts=3), _gen(0), trees=10)
    assert capped.visits.sum(-1).tolist() == [3, 3]


def test_terminal_roots_are_not_searched():
    mdp = gamble()
    terminal = torch.tensor([False, True, False])
    result = uct_search(mdp, _roots(3), SearchConfig(playouts=20), _gen(0), terminal=terminal)
    assert result.visits[1].tolist() == [0, 0] and result.values[1].tolist() == [0, 0]
    assert int(result.action[1]) == 0
    assert result.visits[[0, 2]].sum(-1).tolist() == [20, 20]
    all_terminal = uct_search(mdp, _roots(2), SearchConfig(playouts=20), _gen(0), terminal=torch.ones(2, dtype=torch.bool))
    assert all_terminal.action.tolist() == [0, 0] and all_terminal.visits.sum() == 0


@pytest.mark.parametrize(
    "kwargs",
    [dict(playouts=0), dict(playouts=-5), dict(depth=0), dict(c=-0.1), dict(c=float("nan")), dict(width=0),
     dict(playouts=2.5)],
)
def test_invalid_settings_are_refused(kwargs):
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        SearchConfig(**kwargs)


def test_invalid_tree_count_is_refused():
    with pytest.raises(ValueError, match="trees"):
        uct_search(gamble(), _roots(1), SearchConfig(playouts=4), _gen(0), trees=0)


def test_rollout_policy_replaces_random_rollouts():
    # Race to cell 3: one playout per root action, then rollouts that always go forward,
    # so each root value is that action's exact return: back -3, forward -2.
    forward = lambda states, generator: torch.full((states.shape[0],), FORWARD)  # noqa: E731
    result = uct_search(race(), torch.zeros(1, 1, dtype=torch.long), SearchConfig(playouts=2, depth=10),
                        torch.Generator().manual_seed(0), rollout_policy=forward)
    assert result.values.tolist() == [[-3.0, -2.0]] and result.action.tolist() == [FORWARD]


@pytest.mark.parametrize("epsilon", [0.1, 0.4, 1.0])
def test_epsilon_rollout_moves_at_random_at_that_share_of_steps(epsilon):
    # The policy always plays 0; a random move is 0 one time in 4, so 1 - epsilon * 3/4
    # of the moves are 0 and the rest spread evenly over 1..3 (sd of each share < 0.004).
    always_zero = lambda states, generator: torch.zeros(states.shape[0], dtype=torch.long)  # noqa: E731
    moves = epsilon_rollout(always_zero, epsilon, 4)(torch.zeros(20_000, 1), _gen(0))
    shares = torch.bincount(moves, minlength=4).double() / moves.numel()
    assert shares[0].item() == pytest.approx(1 - epsilon * 3 / 4, abs=0.015)
    assert shares[1:].tolist() == pytest.approx([epsilon / 4] * 3, abs=0.015)


def _forward(states, generator):
    return torch.full((states.shape[0],), FORWARD)


def _forward_return(mdp, asked: list):
    """A leaf value that returns what a forward rollout from the leaf would, and notes the steps it is asked for."""
    def value(states, steps):
        asked.append(steps)
        return rollout(mdp, states.reshape(states.shape[0], -1), steps, states.shape[1:], _gen(1), _forward)
    return value


@pytest.mark.parametrize("weight", [0.3, 1.0])
def test_leaf_value_mixes_with_or_takes_the_place_of_the_rollout(weight):
    # On the deterministic race a leaf value that returns the forward rollout's return
    # gives exactly the search with that rollout policy, mixed with those rollouts or
    # alone: it is asked where each rollout would start, for the steps it would take.
    config = SearchConfig(playouts=60, depth=4, c=2.0, width=2)
    rolled = uct_search(race(), _roots(3), config, _gen(5), rollout_policy=_forward)
    valued = uct_search(race(), _roots(3), config, _gen(5), rollout_policy=_forward,
                        leaf_value=_forward_return(race(), []), value_weight=weight)
    assert torch.equal(rolled.visits, valued.visits) and torch.equal(rolled.values, valued.values)


@pytest.mark.parametrize("mdp", [race(), race(slip=0.3), gamble()], ids=["chain", "slippery", "gamble"])
def test_leaf_value_is_asked_for_the_steps_left_and_never_past_the_end(mdp):
    config = SearchConfig(playouts=60, depth=4, c=2.0, width=2)
    asked = []
    uct_search(mdp, _roots(3), config, _gen(5), leaf_value=_forward_return(mdp, asked))
    steps = torch.cat(asked)
    assert steps.numel() > 0 and int(steps.min()) >= 1 and int(steps.max()) <= config.depth - 1


def test_a_mixed_leaf_scores_half_the_rollout_and_half_the_value():
    # Race to cell 3 from cell 0, one playout per root action, forward rollouts: back
    # returns -3 and forward -2 (as above); a value of 0 everywhere past the tree leaves
    # the tree's step and half of each rollout's return: -1 - 2/2 and -1 - 1/2.
    zero = lambda states, steps: torch.zeros(states.shape[0])  # noqa: E731
    result = uct_search(race(), _roots(1), SearchConfig(playouts=2, depth=10), _gen(0), rollout_policy=_forward,
                        leaf_value=zero, value_weight=0.5)
    assert result.values.tolist() == [[-2.0, -1.5]]
