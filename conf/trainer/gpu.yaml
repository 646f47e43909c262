# One CUDA GPU, mixed precision.
accelerator: gpu
devices: 1
strategy: auto
precision: 16-mixed
max_epochs: 10
