# @package _global_
# The thesis's agent (UCT over learned world and teammate models) with the world model that
# measured best: per entity a distribution over its move (categorical), read from the
# predators' offsets from the prey (relative). docs/learning.md ("mcts_plus") has the
# measurements that chose it. Any of its settings can still be overridden on the command line.
defaults:
  - /agent/mcts_plus_settings@agent
  - _self_
learner:
  world_model: categorical
  world_inputs: relative
