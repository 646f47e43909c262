# Single-process CPU training (the default). Two epochs keep the default experiment within
# its 5-minute budget on 2 cores (see BENCHMARKS.md); raise trainer.max_epochs for real runs.
accelerator: cpu
devices: 1
strategy: auto
precision: 32-true
max_epochs: 2
