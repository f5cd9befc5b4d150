# Greedy-probabilistic predators (the pursuit code PLASTIC was measured with): the greedy
# team's destination, a move drawn by softmaxes over the axes' gaps and the two ways round.
# Options (team.<name>=...): TeamOptions in adhoc_torchrl/envs/options.py (team.epsilon).
defaults:
  - greedy_probabilistic_settings
  - _self_
name: greedy_probabilistic
