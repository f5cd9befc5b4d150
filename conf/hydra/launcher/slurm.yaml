# A Slurm cluster through submitit: python train.py -m hydra/launcher=slurm \
#     hydra.launcher.partition=<partition> hydra.launcher.account=<account> ...
# One Slurm job per sweep point, submitted as a job array; logs and pickles go to
# ${hydra.sweep.dir}/.submitit/<job id>. Set the fields your cluster requires.
defaults:
  - submitit_slurm

timeout_min: 240          # wall-clock limit per job; the thesis protocol at 20x20 needs the most
cpus_per_task: 2
mem_gb: 8
gpus_per_node: 0          # 1 with device=cuda for GPU planning (a CUDA torch in the env: README, "On a GPU machine")
partition: null
account: null
qos: null
array_parallelism: 64     # how many sweep points run at once
signal_delay_s: 120       # SIGUSR1 this long before the limit: the run keeps its last checkpoint
max_num_timeout: 3        # requeue a timed-out job up to this often; it resumes from its checkpoint
setup: []                 # shell lines run before each job, e.g. ["source .venv/bin/activate"] (the set-up's env)
