# The thesis's agent: UCT over a learned world model and a learned teammate model.
name: mcts
