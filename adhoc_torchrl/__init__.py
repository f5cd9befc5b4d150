"""Ad hoc teamwork in TorchRL: the pursuit world, hand-coded teams, learned
world and teammate models, and batched UCT planning over them."""
from adhoc_torchrl.adhoc_env import AdHocEnv
from adhoc_torchrl.learner import LearnerConfig, OnlineLearner
from adhoc_torchrl.mcts_policy import MCTSPolicy
from adhoc_torchrl.models import CategoricalWorldModel, TeammateModel, WorldModel
from adhoc_torchrl.teams import TEAMS, make_team
from adhoc_torchrl.world import PursuitEnv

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
