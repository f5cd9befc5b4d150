seed: 2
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
  name: plastic_nn
team:
  epsilon: 0.0
  cell_order:
  - right
  - left
  - up
  - down
  held_destination: approach
  path: thesis
  name: aware
