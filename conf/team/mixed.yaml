# A team whose teammates follow different rules: team.members lists the rule of predators 1, 2
# and 3 (predator 0, when a team rule plays it, follows the first). Options (team.<name>=...):
# MixedOptions in adhoc_torchrl/envs/options.py.
defaults:
  - mixed_settings
  - _self_
name: mixed
