# Deep Q-Networks (thesis §5.3's model-free baseline), from TorchRL's parts: QValueActor over an
# MLP on predator 0's features, EGreedyModule, DQNLoss with TD(0), a target network, a
# TensorDictReplayBuffer on LazyTensorStorage, Adam. It learns after each training episode of
# the protocol (train.evaluate_after's last entry: 200 episodes by default). Steps are
# environment steps (transitions) unless said otherwise.
name: dqn
hidden: 128            # units per hidden layer of the Q network (ReLU)
layers: 2              # hidden layers
lr: 0.001              # Adam learning rate
gamma: 0.95            # discount of the TD(0) target; reward is -1 a step, so Q ~ -(1 - gamma^T)/(1 - gamma)
batch_size: 64         # transitions per gradient step, sampled uniformly with replacement
capacity: 100000       # replay capacity: the whole 200 x 500-step run, so nothing is overwritten
learning_starts: 256   # no gradient steps before the buffer holds this many transitions
updates_per_step: 1.0  # gradient steps per environment step, taken after each episode
target_update: 100     # HardUpdate interval in gradient steps (TorchRL copies on the step after it counts this
                       # far: every 101 steps), or "soft" for SoftUpdate (Polyak averaging with tau)
tau: 0.01              # soft-update rate, read only when target_update is soft
eps_init: ${train.epsilon}  # exploration starts at the protocol's training epsilon (0.9) ...
eps_end: 0.05          # ... and anneals linearly to this ...
eps_steps: 4000        # ... over this many environment steps (about 100 episodes at 5x5), then stays
loss_function: l2      # TD-error loss: l2, l1 or smooth_l1 (Huber)
double_dqn: false      # Double DQN targets (online argmax, target value)
