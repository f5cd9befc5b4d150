# Greedy predators (docs/world.md, "greedy"): the nearest free cell next to the prey, along the longer axis first.
# Options (team.<name>=...): GreedyOptions in adhoc_torchrl/envs/options.py.
defaults:
  - greedy_settings
  - _self_
name: greedy
