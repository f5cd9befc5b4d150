"""The learned models against the truth (experiment/truth.py): each measure is ~0 for a
model that is the truth and clearly positive for a wrong one, and a run records the
measures at every checkpoint of an agent with learned models, and only there."""
import json
import math

import pytest
import torch

from adhoc_torchrl.agents.base import PlannedModels
from adhoc_torchrl.envs.probabilistic import probabilistic, probabilistic_probs
from adhoc_torchrl.envs.rules import captured, outcome_count, transition, transition_outcomes
from adhoc_torchrl.envs.teams import greedy
from adhoc_torchrl.envs.torus import NUM_MOVES
from adhoc_torchrl.experiment.config import compose_config
from adhoc_torchrl.experiment.protocol import run
from adhoc_torchrl.experiment.report import main as report
from adhoc_torchrl.experiment.truth import (
    KL_FLOOR, PlayedTransitions, distribution_distances, keyed_states, measure, state_keys, team_action_shares,
    teammate_scores, world_scores,
)
from adhoc_torchrl.testing.play import team_states
from test_protocol import event_tags

SIZE = 5


def visited(count: int = 40, seed: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
    """States the greedy team crowds the prey in, with a joint action played there."""
    generator = torch.Generator().manual_seed(seed)
    positions = team_states(greedy, SIZE, generator, batch=count // 4, steps=3)
    return positions, greedy(positions, SIZE, generator)


class ProbabilitiesModel:
    """A 'teammate model' whose logits are the log of given action probabilities."""

    def __init__(self, probs_of):
        self.probs_of = probs_of

    def logits(self, positions: torch.Tensor) -> torch.Tensor:
        return self.probs_of(positions).log()


class TrueCaptureHead:
    def captured(self, positions: torch.Tensor) -> torch.Tensor:
        return captured(positions, SIZE)


class DynamicsModel:
    """A 'world model' that samples from ``dynamics`` and judges captures with ``head``."""

    def __init__(self, dynamics, head):
        self.dynamics, self.capture_head = dynamics, head

    def sample_next(self, positions, joint_action, generator=None):
        next_positions = self.dynamics(positions, joint_action, generator)
        return next_positions, self.capture_head.captured(next_positions)


def true_dynamics(positions, joint_action, generator):
    return transition(positions, joint_action, SIZE, generator)[0]


def standing_still(positions, joint_action, generator):
    return positions.clone()


def test_the_teammate_measure_is_zero_for_the_true_distribution_and_positive_for_a_uniform_one():
    positions, _ = visited()
    exact = ProbabilitiesModel(lambda p: probabilistic_probs(p, SIZE)[:, 1:])
    uniform = ProbabilitiesModel(lambda p: torch.full((p.shape[0], 3, NUM_MOVES), 1 / NUM_MOVES))
    same = teammate_scores(exact, probabilistic, positions, SIZE, 4096, torch.Generator().manual_seed(1))
    assert 0 <= same["teammate_kl"] < 0.01 and same["teammate_top_hit"] == 1.0
    flat = teammate_scores(uniform, probabilistic, positions, SIZE, 4096, torch.Generator().manual_seed(1))
    assert flat["teammate_cross_entropy"] == pytest.approx(math.log(NUM_MOVES))  # any truth against a uniform model
    assert flat["teammate_kl"] > 0.3
    # the cross-entropy of the true distribution is its entropy: KL is what the uniform model adds to it
    assert flat["teammate_kl"] - same["teammate_kl"] == pytest.approx(
        flat["teammate_cross_entropy"] - same["teammate_cross_entropy"], abs=0.01)


def test_the_team_shares_are_the_rules_distribution_within_sampling_error():
    positions, _ = visited(20)
    draws = 4096
    shares = team_action_shares(probabilistic, positions, SIZE, draws, torch.Generator().manual_seed(2))
    truth = probabilistic_probs(positions, SIZE)[:, 1:].double()
    assert (shares - truth).abs().max() < 5 * 0.5 / math.sqrt(draws)  # five standard errors at most
    assert torch.allclose(shares.sum(-1), torch.ones(()).double())


def test_the_true_transition_as_a_world_model_scores_about_zero_and_a_wrong_one_does_not():
    positions, joint = visited()
    truth = DynamicsModel(true_dynamics, TrueCaptureHead())
    same = world_scores(truth, positions, joint, SIZE, True, 4096, torch.Generator().manual_seed(4))
    assert same["world_tv"] < 0.05 and 0 <= same["world_kl"] < 0.02
    assert same["capture_error"] == 0.0 and same.get("capture_error_on_captures", 0.0) == 0.0
    wrong = world_scores(DynamicsModel(standing_still, TrueCaptureHead()), positions, joint, SIZE, True, 64,
                         torch.Generator().manual_seed(4))
    assert wrong["world_tv"] > 0.5 and wrong["world_kl"] > 1.0


def test_a_capture_head_that_never_says_capture_errs_exactly_on_the_captures():
    positions, joint = visited(80)
    never = DynamicsModel(true_dynamics, type("Never", (), {"captured": lambda self, p: torch.zeros(p.shape[0], dtype=torch.bool)})())
    scores = world_scores(never, positions, joint, SIZE, True, 16, torch.Generator().manual_seed(5))
    _, captures = transition_outcomes(positions, joint, SIZE)
    assert captures.any(), "the visited states should hold some captures"
    assert scores["capture_error"] == pytest.approx(captures.double().mean().item())
    assert scores["capture_error_on_captures"] == 1.0


def test_distances_of_small_distributions_are_the_definitions():
    true_keys = torch.tensor([[1, 1, 2, 2]])  # p: half and half
    kl, tv = distribution_distances(true_keys, torch.tensor([[1, 1, 1, 1]]))  # q: all on 1
    assert tv.item() == pytest.approx(0.5)
    z = 1 + KL_FLOOR  # the floored shares 1 and KL_FLOOR, renormalised
    assert kl.item() == pytest.approx(0.5 * math.log(0.5 * z) + 0.5 * math.log(0.5 * z / KL_FLOOR))
    kl, tv = distribution_distances(true_keys, torch.tensor([[2, 1, 2, 1]]))
    assert kl.item() == pytest.approx(0.0, abs=1e-12) and tv.item() == pytest.approx(0.0, abs=1e-12)


def test_the_outcomes_are_every_draw_of_the_transition():
    positions, joint = visited(4)
    outcomes, captures = transition_outcomes(positions, joint, SIZE, prey_can_stay=False)
    assert outcomes.shape == (positions.shape[0], outcome_count(False), 5, 2) == (positions.shape[0], 480, 5, 2)
    assert torch.equal(captures, captured(outcomes.flatten(0, 1), SIZE).view_as(captures))
    generator = torch.Generator().manual_seed(6)
    for _ in range(5):  # whatever the transition draws is one of them
        drawn, _ = transition(positions, joint, SIZE, generator, prey_can_stay=False)
        assert (state_keys(drawn, SIZE).unsqueeze(1) == state_keys(outcomes, SIZE)).any(1).all()
    assert torch.equal(keyed_states(state_keys(outcomes, SIZE), SIZE), outcomes)


def test_the_measure_draws_its_states_from_its_own_stream_and_only_what_the_models_have():
    positions, joint = visited()
    played_pairs = {"positions": positions.to(torch.int16), "joint_actions": joint.to(torch.int8)}
    played = PlayedTransitions(played_pairs)
    exact = ProbabilitiesModel(lambda p: probabilistic_probs(p, SIZE)[:, 1:])
    kwargs = dict(states=10, team_draws=32, world_samples=8)
    teammates_only = measure(PlannedModels(teammates=exact), played, probabilistic, SIZE, True,
                             generator=torch.Generator().manual_seed(7), **kwargs)
    assert teammates_only["states"] == 10 and "world_tv" not in teammates_only and "teammate_kl" in teammates_only
    again = measure(PlannedModels(teammates=exact), played, probabilistic, SIZE, True,
                    generator=torch.Generator().manual_seed(7), **kwargs)
    assert again == teammates_only
    world_only = measure(PlannedModels(world=DynamicsModel(true_dynamics, TrueCaptureHead())), played, probabilistic,
                         SIZE, True, generator=torch.Generator().manual_seed(7), **kwargs)
    assert "teammate_kl" not in world_only and "world_tv" in world_only


TINY = ("world='5'", "eval.episodes=3", "planner.playouts=8", "world.max_steps=20", "train.evaluate_after=[1,2]",
        "eval.truth_team_draws=64", "eval.truth_world_samples=16")
MEASURES = {"teammate_cross_entropy", "teammate_kl", "teammate_top_hit", "world_kl", "world_tv", "capture_error"}


def test_a_run_records_the_measures_in_results_tensorboard_and_the_report(tmp_path):
    results = run(compose_config("agent=mcts", *TINY), tmp_path / "run", progress=False)
    written = json.loads((tmp_path / "run" / "results.json").read_text())
    for evaluation in written["evaluations"]:
        truth = evaluation["truth"]
        assert MEASURES <= set(truth) and 0 < truth["states"] <= sum(evaluation["steps"])
        assert 0 <= truth["world_tv"] <= 1 and 0 <= truth["teammate_top_hit"] <= 1 and truth["seconds"] > 0
    assert written["evaluations"] == results["evaluations"]
    tags = event_tags(tmp_path / "run")
    assert {f"truth/{name}" for name in MEASURES | {"states"}} | {"time/truth_seconds"} <= tags
    assert report([str(tmp_path), "--out", str(tmp_path / "report")]) == 0
    table = (tmp_path / "report" / "report.md").read_text().split("## Models against the truth", 1)[1]
    rows = [line for line in table.splitlines() if line.startswith("| mcts |")]
    assert [row.split(" | ")[4] for row in rows] == ["1", "2"]
    assert f"{written['evaluations'][1]['truth']['world_tv']:.3f}" in rows[1]


TEAMMATE_MEASURES = {name for name in MEASURES if name.startswith("teammate_")}


@pytest.mark.parametrize("agent, planned", [pytest.param("plastic_nn", TEAMMATE_MEASURES, marks=pytest.mark.slow),
                                            ("mcts_true_team", MEASURES - TEAMMATE_MEASURES)])
def test_an_agent_is_measured_on_the_learned_models_it_plans_with_alone(tmp_path, agent, planned):
    # plastic_nn steps the true rules, mcts_true_team samples the true team: neither is measured
    results = run(compose_config(f"agent={agent}", *TINY, "train.evaluate_after=[1]", "logger.tensorboard=false"),
                  tmp_path, progress=False)
    assert set(results["evaluations"][0]["truth"]) & MEASURES == planned


@pytest.mark.parametrize("agent", [("agent=plastic",), ("agent=dqn", "agent.learning_starts=8")])
def test_an_agent_without_learned_models_is_not_measured(tmp_path, agent):
    results = run(compose_config(*agent, *TINY, "train.evaluate_after=[1]"), tmp_path, progress=False)
    assert all("truth" not in evaluation for evaluation in results["evaluations"])
    assert not {tag for tag in event_tags(tmp_path) if tag.startswith("truth/") or tag == "time/truth_seconds"}


def test_the_measure_is_off_at_zero_states(tmp_path):
    results = run(compose_config("agent=mcts_true_team", *TINY, "train.evaluate_after=[1]", "eval.truth_states=0",
                                 "logger.tensorboard=false"), tmp_path, progress=False)
    assert "truth" not in results["evaluations"][0]


def test_a_run_saved_before_the_measures_existed_or_with_other_sizes_may_resume():
    from omegaconf import OmegaConf

    from adhoc_torchrl.experiment.checkpoint import config_changes

    config = OmegaConf.to_container(compose_config("agent=mcts"), resolve=True)
    older = {**config, "eval": {k: v for k, v in config["eval"].items() if not k.startswith("truth_")}}
    assert config_changes(older, config) == []
    assert config_changes({**config, "eval": {**config["eval"], "truth_states": 0}}, config) == []
    assert config_changes({**config, "eval": {**config["eval"], "episodes": 7}}, config) == ["eval.episodes"]
    # a setting newer than the saved run: free at its default, a change away from it
    no_rollout = {**config, "planner": {k: v for k, v in config["planner"].items() if k != "rollout"}}
    assert config_changes(no_rollout, config) == []
    assert config_changes(no_rollout, {**config, "planner": {**config["planner"], "rollout": "team"}}) == ["planner.rollout"]
