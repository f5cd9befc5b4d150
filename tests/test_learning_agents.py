"""agent=mcts learns: after a handful of training episodes its plans over the learned
world and teammate models capture the prey far sooner than a random ad hoc agent,
scored on the same evaluation start states."""
import pytest

from adhoc_torchrl.experiment.config import compose_config
from adhoc_torchrl.experiment.protocol import run

# 5x5 with the greedy team, episodes capped at 60 steps, 64 playouts; five epochs
# over the buffer after each episode, so that ten episodes are enough to learn from.
SMALL = ("world='5'", "world.max_steps=60", "eval.episodes=50", "train.evaluate_after=[10]", "logger.tensorboard=false")


@pytest.mark.slow
def test_mcts_beats_random_after_ten_episodes_on_the_same_start_states(tmp_path):
    mcts = run(
        compose_config("agent=mcts", "seed=0", "planner.playouts=64", "learner.epochs=5", *SMALL),
        tmp_path / "mcts",
        progress=False,
    )
    rand = run(compose_config("agent=random", "seed=0", *SMALL), tmp_path / "random", progress=False)
    assert mcts["start_states_sha1"] == rand["start_states_sha1"]
    assert mcts["trained_episodes"] == 10
    learned, baseline = mcts["evaluations"][0], rand["evaluations"][0]
    # Measured, training seeds 0-7: mcts 8.4-11.9 mean steps with 0-1 capped episodes;
    # random 33.7 with 14 of 50 capped (the all-hand-coded team: 7.3). After 5
    # episodes mcts is still at 16-38; after one it is no better than random (36-38).
    assert learned["mean"] < 0.6 * baseline["mean"], (learned["mean"], baseline["mean"])
    assert learned["capped"] <= 3 < baseline["capped"], (learned["capped"], baseline["capped"])


def test_the_run_log_says_which_precision_the_planner_networks_compute_in(tmp_path, caplog):
    from adhoc_torchrl.learning.precision import resolved_precision

    caplog.set_level("INFO")
    run(compose_config("agent=mcts", "world='5'", "eval.episodes=2", "world.max_steps=5", "planner.playouts=4",
                       "train.evaluate_after=[1]", "logger.tensorboard=false"), tmp_path, progress=False)
    chosen = resolved_precision("auto")
    assert f"the planner's networks compute in {chosen} (planner.precision=auto)" in caplog.text
