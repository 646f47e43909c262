# Two CPU processes with DistributedDataParallel (spawned); one MLflow run, created by the parent.
accelerator: cpu
devices: 2
strategy: ddp_spawn
precision: 32-true
max_epochs: 1
