# Teammate-aware predators (docs/world.md, "aware"): the cells around the prey assigned farthest predator
# first, then a path there. Options (team.<name>=...): AwareOptions in adhoc_torchrl/envs/options.py.
defaults:
  - aware_settings
  - _self_
name: aware
