# UCT over a learned world model and the true team policy (TEAMSTER's agent that learns the
# environment): it learns the world model alone, online, and is told the team of the moment.
defaults:
  - mcts_true_team_settings
  - _self_
name: mcts_true_team
