import torch

from adhoc_torchrl.envs.adhoc_env import AdHocEnv
from adhoc_torchrl.agents.registry import HandCodedPolicy, RandomPolicy
from adhoc_torchrl.experiment.evaluation import evaluation_start_states, play_episodes, summarize


def test_start_states_depend_on_their_seed_alone():
    a = evaluation_start_states(100, 10, seed=7)
    assert torch.equal(a, evaluation_start_states(100, 10, seed=7))
    assert not torch.equal(a, evaluation_start_states(100, 10, seed=8))


def test_play_episodes_scores_steps_to_capture_and_the_cap():
    starts = evaluation_start_states(50, 5, seed=0)
    env = AdHocEnv("greedy", size=5, batch_size=50, max_steps=500, seed=0)
    steps = play_episodes(env, HandCodedPolicy(env.team, 5, torch.Generator().manual_seed(0)), starts)
    assert steps.shape == (50,) and (steps >= 1).all() and (steps < 500).all()
    capped_env = AdHocEnv("greedy", size=20, batch_size=50, max_steps=3, seed=0)
    capped = play_episodes(capped_env, RandomPolicy(torch.Generator().manual_seed(0)), evaluation_start_states(50, 20, 0))
    assert (capped == 3).all()
    assert summarize(capped, 3).capped == 50


def test_handcoded_beats_random_on_the_same_starts():
    starts = evaluation_start_states(100, 10, seed=0)
    env = AdHocEnv("aware", size=10, batch_size=100, seed=0)
    team = summarize(play_episodes(env, HandCodedPolicy(env.team, 10, torch.Generator().manual_seed(0)), starts), 500)
    rand = summarize(play_episodes(env, RandomPolicy(torch.Generator().manual_seed(0)), starts), 500)
    assert team.high < rand.low


def test_t_interval_matches_textbook_values():
    steps = torch.tensor([10, 12, 14, 16, 18])  # mean 14, sd sqrt(10), t(0.95, 4) = 2.1318
    score = summarize(steps, 500, confidence=0.9)
    half = 2.131847 * (10**0.5) / 5**0.5
    assert abs(score.mean - 14) < 1e-9 and abs(score.high - 14 - half) < 1e-4 and abs(14 - score.low - half) < 1e-4
