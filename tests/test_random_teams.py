"""The teams whose moves are random: probabilistic destinations, greedy-probabilistic
and the noise wrapper.

Where a rule is a distribution, the batched team's probabilities equal the pure-Python
reference's, and its draws follow them: a chi-square test pooled over many states
passes, and the same draws fail it against a slightly wrong rule (the test has power).
"""
import pytest
import torch
from scipy.stats import chi2

from adhoc_torchrl.testing import reference as ref
from adhoc_torchrl.testing.play import team_states
from adhoc_torchrl.envs.probabilistic import (
    greedy_probabilistic, greedy_probabilistic_probs, probabilistic, probabilistic_probs,
)
from adhoc_torchrl.envs.registry import make_team
from adhoc_torchrl.envs.teams import greedy


def pooled_chi_square(counts: torch.Tensor, probs: torch.Tensor) -> float:
    """p-value of draws ``counts`` [U, 4] under ``probs`` [U, 4], one chi-square over all
    units; cells expecting fewer than 5 draws are pooled per unit (dropped if the pool
    still expects fewer than 5). A draw of an impossible move fails outright."""
    counts, probs = counts.double(), probs.double()
    if ((probs == 0) & (counts > 0)).any():
        return 0.0
    expected = probs * counts.sum(-1, keepdim=True)
    big = expected >= 5
    stat = torch.where(big, (counts - expected) ** 2 / expected.clamp_min(1e-12), 0.0).sum()
    rare_seen, rare_expected = (counts * ~big).sum(-1), (expected * ~big).sum(-1)
    pooled = rare_expected >= 5
    stat += torch.where(pooled, (rare_seen - rare_expected) ** 2 / rare_expected.clamp_min(1e-12), 0.0).sum()
    dof = (big.sum(-1) + pooled - 1).clamp_min(0).sum()
    return float(chi2.sf(float(stat), int(dof)))


def draws(team, states: torch.Tensor, size: int, repeats: int, generator) -> torch.Tensor:
    """Counts of each predator's moves over ``repeats`` calls: [S, 4 predators, 4 moves]."""
    actions = team(states.repeat(repeats, 1, 1), size, generator).view(repeats, *states.shape[:1], 4)
    return torch.nn.functional.one_hot(actions, 4).sum(0)


RULES = {
    "probabilistic": (probabilistic, probabilistic_probs, ref.probabilistic_probs, {"sharpness": 1.5}),
    "greedy_probabilistic": (greedy_probabilistic, greedy_probabilistic_probs, ref.greedy_probabilistic_probs,
                             {"penalty": 2}),
}


def reference_probs(rule, states: torch.Tensor, size: int, **wrong) -> torch.Tensor:
    worlds = [[tuple(p) for p in row] for row in states.tolist()]
    return torch.tensor([[rule(world, i, size, **wrong) for i in range(4)] for world in worlds])


@pytest.mark.parametrize("name", list(RULES))
@pytest.mark.parametrize("size", [3, 4, 5, 6, 10, 20])
def test_the_probabilities_are_the_reference_ones(name, size, generator):
    team, batched, reference, _ = RULES[name]
    states = team_states(team, size, generator, batch=60 if size == 20 else 150)
    got = batched(states, size)
    assert torch.allclose(got, reference_probs(reference, states, size), atol=1e-6)
    if size >= 5:  # on 3x3 every probabilistic move is toward the prey (and on 4x4 nearly every)
        assert (got.max(-1).values < 0.99).float().mean() > 0.1  # many decisions are really random


@pytest.mark.parametrize("name", list(RULES))
def test_the_draws_follow_the_probabilities_and_not_a_slightly_wrong_rule(name, generator):
    team, batched, reference, wrong = RULES[name]
    size = 10
    states = team_states(team, size, generator, batch=40, steps=5)
    counts = draws(team, states, size, 1000, generator).view(-1, 4)
    assert pooled_chi_square(counts, batched(states, size).view(-1, 4)) > 1e-4
    assert pooled_chi_square(counts, reference_probs(reference, states, size, **wrong).view(-1, 4)) < 1e-8


def test_probabilistic_hand_worked_example():
    # 9x9, prey at (4, 4), predator 0 at (4, 0): distance 4, so rings 1..3 (the cells 1..3
    # from the prey). Every first step from (4, 0) is free. The cells left and right of
    # the prey's column mirror each other; the column itself is reached by up, but for
    # (4, 6) and (4, 7) above the prey, nearer going down round the torus.
    state = [(4, 4), (4, 0), (0, 8), (8, 8), (0, 1)]
    probs = ref.probabilistic_probs(state, 0, 9)
    batched = probabilistic_probs(torch.tensor([state]), 9)[0, 0]
    assert torch.allclose(batched, torch.tensor(probs), atol=1e-6)
    assert probs[0] > probs[1] > probs[2] > 0 and probs[2] == pytest.approx(probs[3])
    # next to the prey: into it, along x first
    assert probabilistic(torch.tensor([[(4, 4), (3, 4), (0, 8), (8, 8), (0, 1)]]), 9)[0, 0] == 3


def test_noise_takes_a_uniform_move_with_probability_epsilon(generator):
    size, epsilon = 10, 0.3
    states = team_states(greedy, size, generator, batch=30, steps=3)
    rule = [ref.greedy_action([tuple(p) for p in row], i, size, None) for row in states.tolist() for i in range(4)]
    deterministic = torch.tensor([a is not None for a in rule])  # greedy's own random fallbacks left out
    chosen = torch.nn.functional.one_hot(torch.tensor([a or 0 for a in rule]), 4).double()
    counts = draws(make_team("greedy", epsilon=epsilon), states, size, 500, generator).view(-1, 4)
    probs = lambda e: ((1 - e) * chosen + e / 4)[deterministic]  # noqa: E731
    assert pooled_chi_square(counts[deterministic], probs(epsilon)) > 1e-4
    assert pooled_chi_square(counts[deterministic], probs(0.25)) < 1e-8


def test_no_noise_is_the_team_itself(generator):
    states = team_states(greedy, 7, generator, batch=50)
    plain = make_team("greedy")(states, 7, torch.Generator().manual_seed(1))
    assert torch.equal(make_team("greedy", epsilon=0.0)(states, 7, torch.Generator().manual_seed(1)), plain)


def test_a_mixed_team_gives_each_teammate_its_members_rule(generator):
    size = 10
    team = make_team("mixed", members=["aware", "probabilistic", "greedy"])
    states = team_states(team, size, generator, batch=40, steps=5)
    # the deterministic members, where their rule is deterministic: predator 0 and 1 aware, 3 greedy
    aware_moves = make_team("aware")(states, size, torch.Generator().manual_seed(0))
    greedy_moves = greedy(states, size, torch.Generator().manual_seed(0))
    fixed_aware = aware_moves == make_team("aware")(states, size, torch.Generator().manual_seed(1))
    fixed_greedy = greedy_moves == greedy(states, size, torch.Generator().manual_seed(1))
    moves = team(states, size, generator)
    for p, expected, fixed in ((0, aware_moves, fixed_aware), (1, aware_moves, fixed_aware), (3, greedy_moves, fixed_greedy)):
        assert fixed[:, p].float().mean() > 0.8
        assert torch.equal(moves[fixed[:, p], p], expected[fixed[:, p], p])
    # the random member: predator 2's draws follow the probabilistic rule
    counts = draws(team, states, size, 1000, generator)[:, 2]
    assert pooled_chi_square(counts, probabilistic_probs(states, size)[:, 2]) > 1e-4
    assert pooled_chi_square(counts, greedy_probabilistic_probs(states, size)[:, 2]) < 1e-8


def test_mixed_members_are_checked_in_one_line():
    with pytest.raises(ValueError, match=r"team.members=\['greedy'\] is invalid: must list 3 teams, one per teammate"):
        make_team("mixed", members=["greedy"])
