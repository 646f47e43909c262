# DistributedDataParallel over the GPUs of one machine (trainer.devices, 2 here),
# one process per GPU launched by Lightning; one MLflow run, metrics logged from rank 0.
# On SLURM use hydra/launcher=slurm_gpu, which starts one task per device (tasks_per_node =
# trainer.devices) and Lightning picks up the SLURM environment (docs/SCALE.md).
accelerator: gpu
devices: 2
strategy: ddp
precision: 16-mixed
max_epochs: 10
