# SLURM through submitit, CPU-only jobs: one task with 4 CPUs (set trainer.num_threads to match).
# Set the partition (and account) of your cluster:
#   vpcframe -m hydra/launcher=slurm_cpu hydra.launcher.partition=cpu strategy=time,location
# The parent MLflow run is created by the submitting process; jobs must reach the same tracking
# store (a shared file system for SQLite, better a tracking server: docs/TRACKING.md).
defaults:
  - submitit_slurm

partition: null
timeout_min: 120
nodes: 1
tasks_per_node: 1
cpus_per_task: 4
gpus_per_node: null
mem_gb: 16
array_parallelism: 32
setup: []
# A job at its time limit (USR2 signal_delay_s before it) saves its resume checkpoint, is
# requeued and resumes the fit, up to max_num_timeout times (docs/SCALE.md, "Time limits").
signal_delay_s: 120
max_num_timeout: 3
