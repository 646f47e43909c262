# SLURM through submitit, GPU jobs: one node and one task per job, with trainer.devices GPUs
# (gpus_per_node); with trainer=ddp the job's process spawns one rank per GPU (a task per rank
# would make every rank a job of its own). Use with trainer=gpu (one GPU) or trainer=ddp
# trainer.devices=N:
#   vpcframe -m hydra/launcher=slurm_gpu hydra.launcher.partition=gpu trainer=ddp trainer.devices=2 \
#     strategy=time,location
defaults:
  - submitit_slurm

partition: null
timeout_min: 240
nodes: 1
tasks_per_node: 1
gpus_per_node: ${trainer.devices}
cpus_per_task: 8
mem_gb: 64
array_parallelism: 16
setup: []
# A job at its time limit (USR2 signal_delay_s before it) saves its resume checkpoint, is
# requeued and resumes the fit, up to max_num_timeout times (docs/SCALE.md, "Time limits").
signal_delay_s: 120
max_num_timeout: 3
