# Parallel jobs on this machine: python train.py -m hydra/launcher=parallel ...
# Each job runs in its own process; with torch's threads pinned to one per job,
# n_jobs jobs use n_jobs cores.
defaults:
  - joblib

n_jobs: 2
prefer: processes
