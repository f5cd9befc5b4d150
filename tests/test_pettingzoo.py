import torch
from pettingzoo.test import parallel_api_test
from torchrl.envs.libs.pettingzoo import PettingZooWrapper

from adhoc_torchrl.envs.pettingzoo_env import PursuitParallelEnv


def test_parallel_api():
    parallel_api_test(PursuitParallelEnv(5, max_steps=50), num_cycles=200)


def test_episode_ends_for_every_agent_with_a_shared_reward():
    env = PursuitParallelEnv(3, max_steps=40)
    obs, _ = env.reset(seed=1)
    assert set(obs) == {f"predator_{i}" for i in range(4)} and obs["predator_0"].shape == (10,)
    for _ in range(40):
        obs, rewards, terms, truncs, _ = env.step({a: env.action_space(a).sample() for a in env.agents})
        assert len(set(rewards.values())) == 1
        if any(terms.values()) or any(truncs.values()):
            assert all(terms.values()) or all(truncs.values())
            break
    assert env.agents == []


def test_torchrl_pettingzoo_wrapper_rolls_out():
    env = PettingZooWrapper(PursuitParallelEnv(5, max_steps=30), seed=0)
    assert list(env.group_map) == ["predator"]
    torch.manual_seed(0)
    td = env.rollout(10)
    assert td["predator", "observation"].shape[-2:] == (4, 10)
    assert (td["next", "predator", "reward"] <= 0).all()
