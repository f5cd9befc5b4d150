hydra:
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}_${agent.name}_${team.name}_${world.size}
  sweep:
    dir: outputs/tts-n20
    subdir: ${agent.name}_${team.name}_${world.size}_seed${seed}
  launcher:
    _target_: hydra._internal.core_plugins.basic_launcher.BasicLauncher
  sweeper:
    _target_: hydra._internal.core_plugins.basic_sweeper.BasicSweeper
    max_batch_size: null
    params: null
  help:
    app_name: train.py
    header: '${hydra.help.app_name} is powered by Hydra.

      '
    footer: 'Powered by Hydra (https://hydra.cc)

      Use --hydra-help to view Hydra specific help

      '
    template: "python train.py [agent=NAME] [team=NAME] [world=N] [planner=lean] [setting=value\
      \ ...]    one run\npython train.py -m agent=A,B team=T,U world=5,10,20 [...]\
      \                a sweep (hydra/launcher=parallel: side by side)\n\nAgents:\
      \  mcts (UCT over learned world and teammate models, the thesis's agent), plastic\
      \ (UCT\n         over the true rules and team), plastic_nn (true rules, learned\
      \ teammate model),\n         mcts_plus (mcts whose world model reads each entity's\
      \ own view and whose\n         teammate model reads the cells around the prey),\n\
      \         mcts_true_team (learned world model, the true team), mcts_library\
      \ (mcts with a\n         library of learned teammate models, one per team met),\
      \ dqn (TorchRL's DQN),\n         handcoded (the team's own rule: the all-hand-coded\
      \ team), random\nTeams:   greedy, aware, probabilistic, greedy_probabilistic,\
      \ mixed (team.members=[A,B,C]: one rule\n         per teammate); options team.epsilon\
      \ (any team), team.cell_order, team.held_destination,\n         team.path (aware)\n\
      Worlds:  5, 10, 20, or world.size=N, ${allowed:world.size}\nPlanners: thesis\
      \ (the default: 1000 playouts of depth 10, random rollouts), lean (100 playouts\n\
      \          in one tree per state, team rollouts: a tenth of the simulated steps)\n\
      \nMain settings (docs/configuration.md lists them all; python train.py --cfg\
      \ job prints a run's):\n  planner.playouts, planner.depth, planner.c, planner.rollout=random|team,\
      \ planner.value_weight, planner.precision=auto|bf16|fp32\n  learner.world_model=mse|categorical,\
      \ learner.epochs, learner.data=buffer|episode\n  train.epsilon, train.evaluate_after=[1,50,200],\
      \ train.team_schedule=[[greedy,200],[aware,200]]\n  eval.episodes, seed, device=cpu|cuda,\
      \ threads=auto|N\n  world.max_steps, world.prey_can_stay\n\nResume: the same\
      \ command with hydra.run.dir=<run dir> (or the same hydra.sweep.dir=<dir>).\n\
      Report: python -m adhoc_torchrl.experiment.report <multirun dir> [--out DIR]\n\
      The thesis's whole table, resumable, with its report: python -m adhoc_torchrl.experiment.reproduce\
      \ [--jobs 2]"
  hydra_help:
    template: 'Hydra (${hydra.runtime.version})

      See https://hydra.cc for more info.


      == Flags ==

      $FLAGS_HELP


      == Configuration groups ==

      Compose your configuration from those groups (For example, append hydra/job_logging=disabled
      to command line)


      $HYDRA_CONFIG_GROUPS


      Use ''--cfg hydra'' to Show the Hydra config.

      '
    hydra_help: ???
  hydra_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][HYDRA] %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
    root:
      level: INFO
      handlers:
      - console
    loggers:
      logging_example:
        level: DEBUG
    disable_existing_loggers: false
  job_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][%(name)s][%(levelname)s] - %(message)s'
      plain:
        format: '%(message)s'
      timed:
        format: '[%(asctime)s] %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: plain
        stream: ext://sys.stdout
      file:
        class: logging.FileHandler
        formatter: timed
        filename: ${hydra.runtime.output_dir}/${hydra.job.name}.log
    root:
      level: INFO
      handlers:
      - console
      - file
    disable_existing_loggers: false
  env: {}
  mode: MULTIRUN
  searchpath: []
  callbacks: {}
  output_subdir: .hydra
  overrides:
    hydra:
    - hydra.sweep.dir=outputs/tts-n20
    - hydra.sweep.subdir=${agent.name}_${team.name}_${world.size}_seed${seed}
    - hydra.mode=MULTIRUN
    task:
    - agent='plastic_nn'
    - world='20'
    - team='aware'
    - seed=1
    - planner.precision=fp32
    - threads=1
  job:
    name: train
    chdir: false
    override_dirname: agent='plastic_nn',planner.precision=fp32,seed=1,team='aware',threads=1,world='20'
    id: '3'
    num: 3
    config_name: config
    env_set: {}
    env_copy: []
    config:
      override_dirname:
        kv_sep: '='
        item_sep: ','
        exclude_keys: []
  runtime:
    version: 1.3.8
    version_base: '1.3'
    cwd: /work/main
    config_sources:
    - path: hydra.conf
      schema: pkg
      provider: hydra
    - path: adhoc_torchrl.conf
      schema: pkg
      provider: main
    - path: ''
      schema: structured
      provider: schema
    output_dir: /work/main/outputs/tts-n20/plastic_nn_aware_20_seed1
    choices:
      world: '20'
      team: aware
      agent: plastic_nn
      planner: thesis
      hydra/env: default
      hydra/callbacks: null
      hydra/job_logging: default
      hydra/hydra_logging: default
      hydra/hydra_help: default
      hydra/help: default
      hydra/sweeper: basic
      hydra/launcher: basic
      hydra/output: default
  verbose: false
