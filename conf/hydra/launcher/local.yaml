# submitit's local executor: the Slurm code path, run here (each job a subprocess).
defaults:
  - submitit_local

timeout_min: 120
cpus_per_task: 1
