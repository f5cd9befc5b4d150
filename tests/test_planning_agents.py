import pytest

from adhoc_torchrl.envs.adhoc_env import AdHocEnv
from adhoc_torchrl.agents.registry import make_agent
from adhoc_torchrl.planning.policy import MCTSPolicy
from adhoc_torchrl.experiment.config import compose_config


@pytest.mark.parametrize("name, learns", [("plastic", False), ("plastic_nn", True), ("mcts", True)])
def test_planning_agents_build_from_their_configs(name, learns):
    cfg = compose_config(f"agent={name}", "planner.playouts=8")
    env = AdHocEnv("greedy", size=5, batch_size=2, seed=0, max_steps=4)
    agent = make_agent(cfg, env)
    assert isinstance(agent.policy, MCTSPolicy) and agent.learns == learns
    rollout = env.rollout(4, agent.policy, break_when_any_done=False)
    assert rollout["root_visits"].sum(-1).eq(8).all()
