# The experiment. Groups: agent (who plays the ad hoc slot), team (its teammates),
# world (the torus size). Everything is overridable: `python train.py world.max_steps=200`.
defaults:
  - _self_
  - agent: handcoded
  - team: greedy
  - world: "5"

seed: 0              # training streams (env, agent, models); evaluation starts do not depend on it
device: cpu
threads: 1           # torch CPU threads per run; small batched tensors gain little from more, and sweeps run jobs side by side

world:
  size: ???          # set by the world group; any size >= 3 via world.size=N
  max_steps: 500     # step cap: a capped episode scores the cap and is counted
  prey_can_stay: true   # the prey's 5 moves, stay included (the thesis code); false: the thesis text's 4

train:
  epsilon: 0.9       # exploration of the ad hoc agent in training episodes
  evaluate_after: [1, 50, 200]   # training episodes after which it is evaluated; training stops at the last

planner:             # UCT of the planning agents (mcts, plastic, plastic_nn), thesis §5.3
  playouts: 1000     # per decision
  depth: 10          # steps per playout, counted from the root: the tree's, then the rollout's
  rollout: random    # rollout moves: random (the thesis) or team (predator 0 moves as the team would, as the agent knows the team)
  c: 10.0            # UCT exploration constant
  width: 8           # distinct sampled outcomes kept below one (node, action)
  parallel_batch: 1024   # root parallelism: trees per state = parallel_batch // states searched
  min_tree_playouts: 8   # ... but no tree with fewer playouts than this

learner:             # the world and teammate models of the learning agents (mcts, plastic_nn)
  world_model: mse   # mse: the thesis's regression of the state change; categorical: a distribution per entity
  hidden: 128
  lr: 0.001
  batch_size: 64
  epochs: 1          # passes over the data after each training episode
  data: buffer       # buffer: every transition so far; episode: the last episode only (the thesis text)
  capacity: 100000
  capture_weight: 30.0   # BCE pos_weight of the capture head: captures are rare

eval:
  episodes: 100      # evaluation episodes, all played as one batch
  seed: 20240501     # fixes the evaluation start states for every agent, team and seed
  confidence: 0.9    # t-interval level

logger:
  tensorboard: true

hydra:
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}_${agent.name}_${team.name}_${world.size}
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}_${agent.name}_${team.name}_${world.size}
  job:
    chdir: false
