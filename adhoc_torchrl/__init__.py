"""Ad hoc teamwork in TorchRL: the pursuit world, hand-coded teams, learned
world and teammate models, and batched UCT planning over them."""
from adhoc_torchrl.adhoc_env import AdHocEnv
from adhoc_torchrl.teams import TEAMS, make_team
from adhoc_torchrl.world import PursuitEnv

__all__ = ["AdHocEnv", "PursuitEnv", "TEAMS", "make_team"]
