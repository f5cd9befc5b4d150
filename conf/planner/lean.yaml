# A tenth of the thesis planner's simulated steps: 100 playouts in one tree per state, with
# rollouts in which predator 0 moves as the agent thinks the team would. docs/planning.md
# ("The lean planner") has its play against the thesis planner and its cost.
playouts: 100
min_tree_playouts: 100
rollout: team
