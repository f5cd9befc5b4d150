# The experiment. Groups: agent (who plays the ad hoc slot), team (its teammates),
# world (the torus size). Every setting, its default and its check are in the settings
# dataclasses (adhoc_torchrl/experiment/config.py lists them); `python train.py --cfg job`
# prints them all. Everything is overridable: `python train.py world.max_steps=200`.
defaults:
  - run_settings
  - _self_
  - agent: handcoded
  - team: greedy
  - world: "5"

hydra:
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}_${agent.name}_${team.name}_${world.size}
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}_${agent.name}_${team.name}_${world.size}
  job:
    chdir: false
