# Probabilistic-destinations predators (the thesis code's third team): a move drawn from
# exp(-distance) weights over the free cells on the rings around the prey nearer than the
# predator. Options (team.<name>=...): TeamOptions in adhoc_torchrl/envs/options.py (team.epsilon).
defaults:
  - probabilistic_settings
  - _self_
name: probabilistic
