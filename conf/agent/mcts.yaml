# The thesis's agent: UCT over a learned world model and a learned teammate model.
name: mcts
planner:
  playouts: 1000         # per decision (thesis §5.3)
  depth: 10              # random rollout steps after the tree
  c: 10.0                # UCT exploration constant
  width: 8               # distinct sampled outcomes kept below one (node, action)
  parallel_batch: 1024   # root parallelism: trees per state = parallel_batch // states searched
  min_tree_playouts: 8   # ... but no tree with fewer playouts than this
learner:                 # the models' online training (adhoc_torchrl.learner.LearnerConfig)
  world_model: mse       # mse (the thesis's) or categorical
  hidden: 128
  lr: 0.001
  batch_size: 64
  epochs: 1
  data: buffer
