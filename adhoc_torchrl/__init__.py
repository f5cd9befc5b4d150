"""Ad hoc teamwork in TorchRL: the pursuit world, hand-coded teams, learned
world and teammate models, and batched UCT planning over them.

The names below are imported on first use, so that the command line checks a
config without loading torch.
"""
from importlib import import_module

_EXPORTS = {
    "AdHocEnv": "adhoc_torchrl.envs.adhoc_env",
    "CategoricalWorldModel": "adhoc_torchrl.learning.world_models",
    "LearnerConfig": "adhoc_torchrl.learning.config",
    "MCTSPolicy": "adhoc_torchrl.planning.policy",
    "OnlineLearner": "adhoc_torchrl.learning.learner",
    "PlannerConfig": "adhoc_torchrl.planning.types",
    "PursuitEnv": "adhoc_torchrl.envs.pursuit_env",
    "SearchConfig": "adhoc_torchrl.planning.types",
    "TEAMS": "adhoc_torchrl.envs.registry",
    "TeammateModel": "adhoc_torchrl.learning.teammate_model",
    "WorldModel": "adhoc_torchrl.learning.world_models",
    "make_team": "adhoc_torchrl.envs.registry",
    "uct_search": "adhoc_torchrl.planning.search",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module 'adhoc_torchrl' has no attribute {name!r}")
    return getattr(import_module(_EXPORTS[name]), name)
