# The thesis's planner (§5.3): 1000 playouts of depth 10, random rollouts, root parallelism.
# The defaults of PlannerConfig (adhoc_torchrl/planning/types.py); the table runs it.
