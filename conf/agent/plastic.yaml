# PLASTIC-Model: UCT over the true rules and the true team policy (learns nothing).
name: plastic
planner:
  playouts: 1000         # per decision (thesis §5.3)
  depth: 10              # random rollout steps after the tree
  c: 10.0                # UCT exploration constant
  width: 8               # distinct sampled outcomes kept below one (node, action)
  parallel_batch: 1024   # root parallelism: trees per state = parallel_batch // states searched
  min_tree_playouts: 8   # ... but no tree with fewer playouts than this
