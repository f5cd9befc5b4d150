seed: 0
device: cpu
threads: 1
world:
  size: 20
  max_steps: 500
  prey_can_stay: true
train:
  epsilon: 0.9
  evaluate_after:
  - 1
  - 50
  - 200
  team_schedule: []
eval:
  episodes: 100
  seed: 20240501
  confidence: 0.9
  truth_states: 1000
  truth_team_draws: 512
  truth_world_samples: 256
planner:
  playouts: 1000
  depth: 10
  c: 10.0
  width: 8
  rollout: random
  rollout_epsilon: 0.0
  root: uct
  value_weight: 0.0
  parallel_batch: 1024
  min_tree_playouts: 8
  precision: fp32
learner:
  world_model: mse
  world_inputs: absolute
  teammate_model: shared
  teammate_inputs: thesis
  hidden: 128
  prey_hidden: 0
  lr: 0.001
  lr_decay: 0
  batch_size: 64
  epochs: 1
  data: buffer
  capacity: 100000
  capture_weight: 30.0
logger:
  tensorboard: true
agent:
  hidden: 128
  layers: 2
  lr: 0.001
  gamma: 0.95
  batch_size: 64
  capacity: 100000
  learning_starts: 256
  updates_per_step: 1.0
  target_update: 100
  tau: 0.01
  eps_init: ${train.epsilon}
  eps_end: 0.05
  eps_steps: 4000
  loss_function: l2
  double_dqn: false
  name: dqn
team:
  epsilon: 0.0
  cell_order:
  - right
  - left
  - up
  - down
  name: greedy
