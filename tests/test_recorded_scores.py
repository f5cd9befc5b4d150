"""Seeded runs of every agent give the scores in tests/recorded_scores.json: a change
that means to keep every number, such as a refactor, must leave these equal to the
episode. The hand-coded team's case runs by default; the others are in the slow set.

Re-record (``python tests/test_recorded_scores.py``) only in a change that means
to move numbers, and say so in its message.
"""
import json
from pathlib import Path

import pytest

from adhoc_torchrl.experiment.config import compose_config
from adhoc_torchrl.experiment.protocol import run

RECORDED = Path(__file__).with_name("recorded_scores.json")
# planner.precision=bf16: the scores were recorded with the planner's networks in bf16,
# which planner.precision=auto chooses only where the CPU computes bf16 natively
SMALL = ("world='5'", "eval.episodes=8", "planner.playouts=16", "world.max_steps=40",
         "train.evaluate_after=[1,2]", "logger.tensorboard=false", "seed=3", "planner.precision=bf16")
CASES = {
    "handcoded-greedy": ("agent=handcoded", "team=greedy"),
    "handcoded-aware": ("agent=handcoded", "team=aware"),
    "random-aware": ("agent=random", "team=aware"),
    "plastic-greedy": ("agent=plastic", "team=greedy"),
    "plastic-aware-team-rollouts": ("agent=plastic", "team=aware", "planner.rollout=team"),
    "plastic_nn-aware": ("agent=plastic_nn", "team=aware"),
    "mcts-greedy": ("agent=mcts", "team=greedy"),
    "mcts-aware-categorical-team-rollouts": ("agent=mcts", "team=aware", "learner.world_model=categorical", "planner.rollout=team"),
    "dqn-greedy": ("agent=dqn", "team=greedy"),
}


def scores(case: str, run_dir: Path) -> list[list[int]]:
    results = run(compose_config(*CASES[case], *SMALL), run_dir, progress=False)
    return [evaluation["steps"] for evaluation in results["evaluations"]]


DEFAULT_SET = {"handcoded-greedy"}  # the cheap one: the team, the world and the evaluation, with no planner


@pytest.mark.parametrize("case", [pytest.param(case, marks=() if case in DEFAULT_SET else pytest.mark.slow)
                                  for case in CASES])
def test_seeded_scores_are_the_recorded_ones(case, tmp_path):
    assert scores(case, tmp_path) == json.loads(RECORDED.read_text())[case]


if __name__ == "__main__":
    import tempfile

    with tempfile.TemporaryDirectory() as root:
        recorded = {case: scores(case, Path(root) / case) for case in CASES}
    RECORDED.write_text(json.dumps(recorded, indent=1) + "\n")
