"""Ad hoc teamwork in TorchRL: the pursuit world, hand-coded teams, learned
world and teammate models, and batched UCT planning over them."""
from adhoc_torchrl.envs.adhoc_env import AdHocEnv
from adhoc_torchrl.learning.learner import LearnerConfig, OnlineLearner
from adhoc_torchrl.planning.policy import MCTSPolicy
from adhoc_torchrl.learning.models import CategoricalWorldModel, TeammateModel, WorldModel
from adhoc_torchrl.envs.teams import TEAMS, make_team
from adhoc_torchrl.envs.pursuit_env import PursuitEnv

__all__ = [
    "AdHocEnv",
    "CategoricalWorldModel",
    "LearnerConfig",
    "MCTSPolicy",
    "OnlineLearner",
    "PursuitEnv",
    "TEAMS",
    "TeammateModel",
    "WorldModel",
    "make_team",
]
