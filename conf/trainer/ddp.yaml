# DistributedDataParallel over the GPUs of one machine (trainer.devices, 2 here): the job's
# process spawns one rank per GPU and keeps the one MLflow run (metrics logged from rank 0).
# On SLURM, hydra/launcher=slurm_gpu asks for one task with trainer.devices GPUs (docs/SCALE.md).
accelerator: gpu
devices: 2
strategy: ddp_spawn
precision: 16-mixed
max_epochs: 10
