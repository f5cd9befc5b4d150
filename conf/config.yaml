# The experiment. Groups: agent (who plays the ad hoc slot), team (its teammates),
# world (the torus size), planner (thesis or lean). Every setting, its type, default and check are in the settings
# dataclasses (adhoc_torchrl/experiment/config.py lists them; docs/configuration.md is
# written from them). Everything is overridable: `python train.py world.max_steps=200`.
defaults:
  - run_settings
  - _self_
  - planner: thesis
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
    name: train           # the log is <run dir>/train.log, whichever entry point runs
    chdir: false
  help:
    app_name: train.py
    template: |-
      python train.py [agent=NAME] [team=NAME] [world=N] [planner=lean] [setting=value ...]    one run
      python train.py -m agent=A,B team=T,U world=5,10,20 [...]                a sweep (hydra/launcher=parallel: side by side)

      Agents:  mcts (UCT over learned world and teammate models, the thesis's agent), plastic (UCT
               over the true rules and team), plastic_nn (true rules, learned teammate model),
               mcts_plus (mcts whose world model reads each entity's own view and whose
               teammate model reads the cells around the prey),
               mcts_true_team (learned world model, the true team), mcts_library (mcts with a
               library of learned teammate models, one per team met), dqn (TorchRL's DQN),
               handcoded (the team's own rule: the all-hand-coded team), random
      Teams:   greedy, aware, probabilistic, greedy_probabilistic, mixed (team.members=[A,B,C]: one rule
               per teammate); options team.epsilon (any team), team.cell_order, team.held_destination,
               team.path (aware)
      Worlds:  5, 10, 20, or world.size=N, ${allowed:world.size}
      Planners: thesis (the default: 1000 playouts of depth 10, random rollouts), lean (100 playouts
                in one tree per state, team rollouts: a tenth of the simulated steps)

      Main settings (docs/configuration.md lists them all; python train.py --cfg job prints a run's):
        planner.playouts, planner.depth, planner.c, planner.rollout=random|team, planner.value_weight, planner.precision=auto|bf16|fp32
        learner.world_model=mse|categorical, learner.epochs, learner.data=buffer|episode
        train.epsilon, train.evaluate_after=[1,50,200], train.team_schedule=[[greedy,200],[aware,200]]
        eval.episodes, seed, device=cpu|cuda, threads=auto|N
        world.max_steps, world.prey_can_stay

      Resume: the same command with hydra.run.dir=<run dir> (or the same hydra.sweep.dir=<dir>).
      Report: python -m adhoc_torchrl.experiment.report <multirun dir> [--out DIR]
      The thesis's whole table, resumable, with its report: python -m adhoc_torchrl.experiment.reproduce [--jobs 2]
  job_logging:            # the run's lines on the console as they are, and with a time in <run dir>/train.log
    version: 1
    formatters:
      plain: {format: "%(message)s"}
      timed: {format: "[%(asctime)s] %(message)s"}
    handlers:
      console: {class: logging.StreamHandler, formatter: plain, stream: ext://sys.stdout}
      file: {class: logging.FileHandler, formatter: timed, filename: "${hydra.runtime.output_dir}/${hydra.job.name}.log"}
    root: {level: INFO, handlers: [console, file]}
    disable_existing_loggers: false
