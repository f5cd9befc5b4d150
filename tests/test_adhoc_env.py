import pytest
import torch
from torchrl.envs.utils import check_env_specs

from adhoc_torchrl.envs.adhoc_env import AdHocEnv
from adhoc_torchrl.envs.teams import aware, greedy
from adhoc_torchrl.envs.rules import transition


@pytest.mark.parametrize("team", ["greedy", "aware"])
@pytest.mark.parametrize("batch", [1, 16])
def test_specs(team, batch):
    check_env_specs(AdHocEnv(team, size=10, batch_size=batch, seed=0))


@pytest.mark.parametrize("team", [greedy, aware])
def test_step_plays_the_team_and_reports_its_actions(team):
    env = AdHocEnv(team, size=7, batch_size=64, seed=5)
    td = env.reset()
    td["action"] = torch.randint(4, (64,), generator=torch.Generator().manual_seed(0))
    replay = torch.Generator()
    replay.set_state(env.rng.get_state())  # replay the env's stream by hand
    out = env.step(td.clone())["next"]
    team_actions = team(td["positions"], 7, replay)
    expected, capture = transition(td["positions"], torch.cat((td["action"][:, None], team_actions[:, 1:]), -1), 7, replay)
    assert torch.equal(out["teammate_action"], team_actions[:, 1:])
    assert torch.equal(out["positions"], expected)
    assert torch.equal(out["terminated"].view(-1), capture)


def test_rollout_keeps_teammate_actions_for_learning():
    env = AdHocEnv("aware", size=5, batch_size=4, seed=0)
    torch.manual_seed(0)
    td = env.rollout(20, break_when_any_done=False)
    assert td["next", "teammate_action"].shape == (4, 20, 3)
    assert "agents" not in td.keys(), "the joint action stays internal; the ad hoc action is 'action'"
