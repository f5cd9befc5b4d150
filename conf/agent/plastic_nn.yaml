# PLASTIC-Model(NN): UCT over the true rules and a learned teammate model.
defaults:
  - plastic_nn_settings
  - _self_
name: plastic_nn
