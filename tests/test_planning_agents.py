import pytest
import torch

from adhoc_torchrl.envs.adhoc_env import AdHocEnv
from adhoc_torchrl.envs.registry import make_team
from adhoc_torchrl.agents.registry import make_agent
from adhoc_torchrl.planning.policy import MCTSPolicy
from adhoc_torchrl.experiment.config import compose_config


@pytest.mark.parametrize("name, learns", [("plastic", False), ("plastic_nn", True), ("mcts", True), ("mcts_plus", True),
                                         ("mcts_true_team", True)])
def test_planning_agents_build_from_their_configs(name, learns):
    cfg = compose_config(f"agent={name}", "planner.playouts=8")
    env = AdHocEnv("greedy", size=5, batch_size=2, seed=0, max_steps=4)
    agent = make_agent(cfg, env)
    assert isinstance(agent.policy, MCTSPolicy) and agent.learns == learns
    rollout = env.rollout(4, agent.policy, break_when_any_done=False)
    assert rollout["root_visits"].sum(-1).eq(8).all()


def test_mcts_plus_is_mcts_with_its_three_changes_and_every_setting_still_open():
    from adhoc_torchrl.learning.world_models import WorldModel

    plus, thesis = compose_config("agent=mcts_plus"), compose_config("agent=mcts")
    changed = ("world_model", "world_inputs", "teammate_inputs", "prey_hidden")
    assert tuple(plus.learner[k] for k in changed) == ("mse", "egocentric", "targets", 16)
    assert tuple(thesis.learner[k] for k in changed) == ("mse", "absolute", "thesis", 0)
    assert plus.planner == thesis.planner and plus.agent.name == "mcts_plus"
    assert {**plus.learner, "world_inputs": "absolute", "teammate_inputs": "thesis", "prey_hidden": 0} == {**thesis.learner}
    env = AdHocEnv("greedy", size=5, batch_size=2, seed=0, max_steps=4)
    learner = make_agent(plus, env).learner
    assert isinstance(learner.world_model, WorldModel) and learner.world_model.inputs == "egocentric"
    assert learner.world_model.net.prey[0].out_features == 16 and learner.world_model.net.predator[0].out_features == 128
    assert learner.teammate_model.inputs == "targets"
    assert compose_config("agent=mcts_plus", "learner.world_model=categorical").learner.world_model == "categorical"
    assert compose_config("agent=mcts_plus", "learner.teammate_inputs=thesis").learner.teammate_inputs == "thesis"
    assert compose_config("agent=mcts_plus", "planner=lean").planner.playouts == compose_config("planner=lean").planner.playouts


@pytest.mark.parametrize("name", ["plastic", "mcts_true_team"])
def test_agents_told_the_team_plan_with_the_team_of_the_moment(name):
    env = AdHocEnv("greedy", size=5, batch_size=64, seed=0, max_steps=4)
    simulator = make_agent(compose_config(f"agent={name}", "planner.playouts=8"), env).policy.simulator
    positions = env.reset()["positions"]
    aware = make_team("aware")
    assert not torch.equal(aware(positions, 5)[:, 1:], make_team("greedy")(positions, 5)[:, 1:])  # the switch shows
    env.set_team(aware)  # a team switch, after the agent was built
    assert torch.equal(simulator.teammates(positions, torch.Generator().manual_seed(1)), aware(positions, 5)[:, 1:])


@pytest.mark.parametrize("name", ["plastic", "plastic_nn", "mcts", "mcts_plus", "mcts_true_team", "mcts_library"])
def test_the_lean_planner_searches_one_tree_of_a_tenth_of_the_playouts_with_team_rollouts(name):
    thesis, lean = compose_config().planner, compose_config("planner=lean").planner
    assert lean.playouts * lean.depth * 10 <= thesis.playouts * thesis.depth
    env = AdHocEnv("greedy", size=5, batch_size=3, seed=0, max_steps=4)
    policy = make_agent(compose_config(f"agent={name}", "planner=lean"), env).policy
    assert policy.rollout_policy is not None and policy.trees_for(1) == policy.trees_for(3) == 1
    rollout = env.rollout(2, policy, break_when_any_done=False)
    assert rollout["root_visits"].sum(-1).eq(lean.playouts).all()
