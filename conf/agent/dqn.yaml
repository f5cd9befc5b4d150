# Deep Q-Networks (thesis §5.3's model-free baseline), from TorchRL's parts: QValueActor over an
# MLP on predator 0's features, EGreedyModule, DQNLoss with TD(0), a target network, a
# TensorDictReplayBuffer on LazyTensorStorage, Adam. Its hyperparameters, their defaults and
# checks: DQNConfig in adhoc_torchrl/agents/config.py (agent.<name>=... overrides them).
defaults:
  - dqn_settings
  - _self_
name: dqn
eps_init: ${train.epsilon}   # exploration starts at the protocol's training epsilon
