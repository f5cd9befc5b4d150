# Uniformly random moves.
defaults:
  - random_settings
  - _self_
name: random
