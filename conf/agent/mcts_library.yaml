# The thesis's agent with a library of learned teammate models, one per team it has met: a belief
# over them from the teammates' observed actions (polynomial weights), planning with the most
# believed one, a new model when none explains the team. Its settings, their defaults and checks:
# LibraryConfig in adhoc_torchrl/learning/config.py (agent.eta=..., agent.margin=..., ...).
defaults:
  - mcts_library_settings
  - _self_
name: mcts_library
