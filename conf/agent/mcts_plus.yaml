# @package _global_
# The thesis's agent (UCT over learned world and teammate models) with one change: its world
# model reads each predator's offset from the prey (relative), not the 10 coordinates. The
# candidate for the across-seed test: docs/learning.md ("A better learned agent") has what one
# seed showed. Any of its settings can still be overridden on the command line.
defaults:
  - /agent/mcts_plus_settings@agent
  - _self_
learner:
  world_inputs: relative
