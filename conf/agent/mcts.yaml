# The thesis's agent: UCT over a learned world model and a learned teammate model.
defaults:
  - mcts_settings
  - _self_
name: mcts
