# PLASTIC-Model: UCT over the true rules and the true team policy (learns nothing).
defaults:
  - plastic_settings
  - _self_
name: plastic
