"""No leak: the ``mcts`` agent plans over its learned models only, and
``mcts_true_team`` over its learned world model and the true team.

While a planner search runs, the true rules (the transition, the capture test,
the move resolution) and the hand-coded team policies must not be called. The
env itself steps the real world with them, so the guard fires only for calls
made from inside ``uct_search``.

Every module of the package that holds one of those functions under some name
(``from ... import transition``) gets the guarded version, as does the team
registry that ``make_team`` draws from; ``plastic`` and ``plastic_nn``, which
plan over the true rules by design, are the positive controls: the same guard
must fire for them, or it proves nothing. ``mcts_true_team`` is told the team, so
the team's calls inside its searches are counted there, and must be there.

The models-against-the-truth metric (``experiment/truth.py``) reads the true team and
rules at every checkpoint: outside every search, from the run and not from the agent,
whose decisions are the same with the metric on and off.
"""
from __future__ import annotations

import sys
from collections import Counter
from functools import wraps

import pytest

from adhoc_torchrl.envs import probabilistic, registry, rules, teams
from adhoc_torchrl.experiment.protocol import Experiment
from adhoc_torchrl.planning import search
from adhoc_torchrl.experiment.config import compose_config

FAST = (
    "world='5'",
    "eval.episodes=4",
    "planner.playouts=8",
    "world.max_steps=20",
    "train.evaluate_after=[1,2]",
    "logger.tensorboard=false",
)

TRUE_RULES = {
    name: getattr(rules, name)
    for name in ("transition", "transition_outcomes", "captured", "captured_ids", "apply_moves", "apply_moves_ids")
}
TRUE_TEAM = {
    "greedy": teams.greedy,
    "aware": teams.aware,
    "probabilistic": probabilistic.probabilistic,
    "greedy_probabilistic": probabilistic.greedy_probabilistic,
    "mixed": registry.mixed,
    "make_team": registry.make_team,
}


class Leak(AssertionError):
    """A true rule or team policy was called from inside a planner search."""


class Guard:
    """Counts calls of the guarded functions inside and outside a search; raises on
    a call inside one when ``raising`` is set."""

    def __init__(self):
        self.depth = 0
        self.searches = 0
        self.raising = True
        self.inside: Counter[str] = Counter()
        self.outside: Counter[str] = Counter()
        self.patched: set[tuple[str, str]] = set()

    def searching(self, function):
        @wraps(function)
        def flagged(*args, **kwargs):
            self.depth += 1
            self.searches += 1
            try:
                return function(*args, **kwargs)
            finally:
                self.depth -= 1

        return flagged

    def forbidden(self, name, function):
        @wraps(function)
        def guarded(*args, **kwargs):
            if self.depth > 0:
                self.inside[name] += 1
                if self.raising:
                    raise Leak(f"{name} called from inside a planner search")
            else:
                self.outside[name] += 1
            return function(*args, **kwargs)

        return guarded


@pytest.fixture
def guard(monkeypatch):
    """Install the guard in every loaded module of the package that holds a guarded
    function or ``uct_search``, and in the team registry."""
    guard = Guard()
    replacements = {id(search.uct_search): ("uct_search", guard.searching(search.uct_search))}
    for name, function in {**TRUE_RULES, **TRUE_TEAM}.items():
        replacements[id(function)] = (name, guard.forbidden(name, function))
    for module_name, module in list(sys.modules.items()):
        if module is None or not (module_name == "adhoc_torchrl" or module_name.startswith("adhoc_torchrl.")):
            continue
        for attr, value in list(vars(module).items()):
            if id(value) in replacements and replacements[id(value)][1] is not value:
                monkeypatch.setattr(module, attr, replacements[id(value)][1])
                guard.patched.add((module_name, attr))
    for name in list(registry.TEAMS):
        monkeypatch.setitem(registry.TEAMS, name, replacements[id(TRUE_TEAM[name])][1])
    return guard


def play(tmp_path, *overrides) -> dict:
    """Training episodes and the evaluations after them, built after the guard is in."""
    return Experiment(compose_config(*overrides, *FAST), tmp_path).run()


def test_the_guard_patches_every_holder(guard):
    expected = {
        ("adhoc_torchrl.planning.simulators", "transition"),
        ("adhoc_torchrl.envs.pursuit_env", "transition"),
        ("adhoc_torchrl.envs.rules", "transition"),
        ("adhoc_torchrl.envs.rules", "captured_ids"),
        ("adhoc_torchrl.experiment.truth", "transition_outcomes"),
        ("adhoc_torchrl.envs.teams", "greedy"),
        ("adhoc_torchrl.envs.teams", "aware"),
        ("adhoc_torchrl.planning.policy", "uct_search"),
        ("adhoc_torchrl.planning.search", "uct_search"),
    }
    assert expected <= guard.patched, expected - guard.patched
    assert all(hasattr(getattr(sys.modules[m], a), "__wrapped__") for m, a in guard.patched)
    assert all(hasattr(policy, "__wrapped__") for policy in registry.TEAMS.values())


@pytest.mark.parametrize("agent, world_model, rollout", [
    ("mcts", "mse", "random"), ("mcts_plus", "mse", "random"),
    *(pytest.param("mcts", *pair, marks=pytest.mark.slow) for pair in [("categorical", "random"), ("mse", "team"), ("categorical", "team")]),
    pytest.param("mcts_plus", "mse", "team", marks=pytest.mark.slow),  # its team rollouts read predator 0's targets view
])
def test_mcts_never_reads_the_true_rules_or_team(guard, tmp_path, agent, world_model, rollout):
    results = play(tmp_path, f"agent={agent}", f"learner.world_model={world_model}", f"planner.rollout={rollout}")
    assert not guard.inside, dict(guard.inside)
    assert results["trained_episodes"] == 2 and len(results["evaluations"]) == 2
    # Not vacuous: the planner searched, and the env stepped the real world through
    # the guarded functions (outside any search) while it did.
    assert guard.searches > 0
    assert guard.outside["transition"] > 0 and guard.outside["captured_ids"] > 0
    assert guard.outside["greedy"] > 0
    # the truth metric read the true rules at each checkpoint, outside every search
    assert guard.outside["transition_outcomes"] == 2 and all("truth" in e for e in results["evaluations"])


def test_mcts_with_a_learned_leaf_value_never_reads_the_true_rules_or_team(guard, tmp_path):
    # its playouts end in the value it learned from its own episodes
    results = play(tmp_path, "agent=mcts", "planner.value_weight=1")
    assert not guard.inside, dict(guard.inside)
    assert results["trained_episodes"] == 2 and guard.searches > 0 and guard.outside["transition"] > 0


def test_the_library_agent_never_reads_the_true_rules_or_team(guard, tmp_path):
    # its belief and spawns read the observed actions only, also across a team switch
    results = play(tmp_path, "agent=mcts_library", "train.team_schedule=[[greedy,1],[aware,1]]")
    assert not guard.inside, dict(guard.inside)
    assert guard.searches > 0 and guard.outside["aware"] > 0
    assert results["team"] == "greedy_then_aware"


@pytest.mark.parametrize("world_model, rollout", [("mse", "team"), pytest.param("categorical", "random", marks=pytest.mark.slow)])
def test_the_true_team_agent_reads_the_team_of_the_moment_but_never_the_true_rules(guard, tmp_path, world_model, rollout):
    guard.raising = False  # its searches call the team's rule by design; they are counted instead
    results = play(tmp_path, "agent=mcts_true_team", f"learner.world_model={world_model}", f"planner.rollout={rollout}",
                   "train.team_schedule=[[greedy,1],[aware,1]]")
    assert results["trained_episodes"] == 2 and results["team"] == "greedy_then_aware"
    assert not {name: n for name, n in guard.inside.items() if name in TRUE_RULES}, dict(guard.inside)
    # Not vacuous: it searched with each team while that team played, and the env
    # stepped the real world through the guarded rules meanwhile.
    assert guard.inside["greedy"] > 0 and guard.inside["aware"] > 0
    assert guard.outside["transition"] > 0 and guard.outside["captured_ids"] > 0


@pytest.mark.parametrize("team", ["greedy", "aware"])
def test_guard_fires_for_plastic_on_its_true_team(guard, tmp_path, team):
    # plastic samples its teammates from the true team first, so the team's rule trips it.
    with pytest.raises(Leak, match=f"{team} called from inside a planner search"):
        play(tmp_path, "agent=plastic", f"team={team}")


def test_guard_fires_for_plastic_nn_on_the_true_rules(guard, tmp_path):
    # plastic_nn's teammates are learned; its dynamics are the true transition.
    with pytest.raises(Leak, match="transition called from inside a planner search"):
        play(tmp_path, "agent=plastic_nn")


def test_each_guarded_function_is_seen_inside_the_true_simulators(guard, tmp_path):
    """With raising off, the true simulators' calls are all counted: the team, the
    transition and the capture test inside it (for plastic); the transition but no
    team for plastic_nn, whose teammates are learned."""
    guard.raising = False
    play(tmp_path / "plastic", "agent=plastic", "planner.rollout=team")
    assert guard.inside["greedy"] > 0 and guard.inside["transition"] > 0
    assert guard.inside["captured_ids"] >= guard.inside["transition"] and guard.inside["apply_moves_ids"] > 0
    guard.inside.clear()
    play(tmp_path / "plastic_nn", "agent=plastic_nn")
    assert guard.inside["transition"] > 0 and guard.inside["greedy"] == 0


def same_state(first, second) -> bool:
    """Whether two nested states (tensors, numbers, ...) hold the same values."""
    import torch

    leaves = [torch.utils._pytree.tree_leaves(state) for state in (first, second)]
    return len(leaves[0]) == len(leaves[1]) and all(
        torch.equal(a, b) if isinstance(a, torch.Tensor) else a == b for a, b in zip(*leaves))


@pytest.mark.parametrize("agent", ["mcts", pytest.param("mcts_library", marks=pytest.mark.slow)])
def test_the_truth_metric_reads_the_truth_outside_the_agent_and_changes_none_of_its_decisions(guard, tmp_path, monkeypatch, agent):
    import copy

    import torch

    measured = Experiment.against_truth
    seen = []

    def watched(self, *args):
        before = copy.deepcopy(self.agent.state_dict())
        scores = measured(self, *args)
        # no search under way, and the agent's streams and models are as the metric found them
        seen.append(guard.depth == 0 and same_state(before, self.agent.state_dict()))
        return scores

    monkeypatch.setattr(Experiment, "against_truth", watched)
    on = play(tmp_path / "on", f"agent={agent}")
    off = play(tmp_path / "off", f"agent={agent}", "eval.truth_states=0")
    assert not guard.inside, dict(guard.inside)
    assert seen == [True, True]
    assert all("truth" in e for e in on["evaluations"]) and not any("truth" in e for e in off["evaluations"])
    assert [e["steps"] for e in on["evaluations"]] == [e["steps"] for e in off["evaluations"]]
    trained = [torch.load(tmp_path / name / "checkpoint.pt", weights_only=False)["agent"] for name in ("on", "off")]
    assert same_state(*trained)
