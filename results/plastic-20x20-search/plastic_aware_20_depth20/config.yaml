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
planner:
  playouts: 1000
  depth: 20
  c: 10.0
  width: 8
  rollout: random
  parallel_batch: 1024
  min_tree_playouts: 8
  precision: bf16
learner:
  world_model: mse
  hidden: 128
  lr: 0.001
  batch_size: 64
  epochs: 1
  data: buffer
  capacity: 100000
  capture_weight: 30.0
eval:
  episodes: 100
  seed: 20240501
  confidence: 0.9
logger:
  tensorboard: false
agent:
  name: plastic
team:
  cell_order:
  - right
  - left
  - up
  - down
  held_destination: approach
  path: thesis
  name: aware
