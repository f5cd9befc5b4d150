# @package _global_
# The thesis's agent (UCT over learned world and teammate models) with three changes: its world
# model reads each entity's own view of the step (egocentric: a predator's move, its offsets to
# the others and their moves; the prey's offsets to the predators), one network for the prey
# and one shared by the four predators, instead of the 10 coordinates; and its teammate model
# also reads every predator's distance to each cell around the prey and who wins a tie for it
# (targets); the prey's network is small (16 units a layer), so that it fits the mean of
# the prey's random move rather than the noise of its draws. docs/learning.md ("A better
# learned agent") has what they were chosen by. Any of its settings can still be overridden
# on the command line.
defaults:
  - /agent/mcts_plus_settings@agent
  - _self_
learner:
  world_inputs: egocentric
  teammate_inputs: targets
  prey_hidden: 16
