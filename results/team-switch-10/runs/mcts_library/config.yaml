seed: 0
device: cpu
threads: 1
world:
  size: 10
  max_steps: 500
  prey_can_stay: true
train:
  epsilon: 0.9
  evaluate_after:
  - 100
  - 105
  - 110
  - 125
  - 150
  - 155
  - 160
  - 175
  team_schedule:
  - - greedy
    - 100
  - - aware
    - 50
  - - greedy
    - 25
planner:
  playouts: 1000
  depth: 10
  c: 10.0
  width: 8
  rollout: random
  parallel_batch: 1024
  min_tree_playouts: 8
  precision: bf16
learner:
  world_model: mse
  teammate_model: shared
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
  tensorboard: true
agent:
  belief: bayes
  eta: 0.2
  floor: 0.01
  margin: 0.5
  min_episodes: 5
  patience: 2
  fit_decay: 0.8
  name: mcts_library
team:
  epsilon: 0.0
  cell_order:
  - right
  - left
  - up
  - down
  name: greedy
