# The experiment. Groups: agent (who plays the ad hoc slot), team (its teammates),
# world (the torus size). Everything is overridable: `python train.py world.max_steps=200`.
defaults:
  - _self_
  - agent: handcoded
  - team: greedy
  - world: "5"

seed: 0              # training streams (env, agent, models); evaluation starts do not depend on it
device: cpu

world:
  size: ???          # set by the world group; any size >= 3 via world.size=N
  max_steps: 500     # step cap: a capped episode scores the cap and is counted
  prey_can_stay: false

train:
  epsilon: 0.9       # exploration of the ad hoc agent in training episodes
  evaluate_after: [1, 50, 200]   # training episodes after which it is evaluated; training stops at the last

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
