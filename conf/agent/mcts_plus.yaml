# @package _global_
# The thesis's agent (UCT over learned world and teammate models) with the one change that
# measured best: its world model reads each predator's offset from the prey (relative), not
# the 10 coordinates. docs/learning.md ("A better learned agent") has the measurements that
# chose it. Any of its settings can still be overridden on the command line.
defaults:
  - /agent/mcts_plus_settings@agent
  - _self_
learner:
  world_inputs: relative
