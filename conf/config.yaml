# The default experiment: the synthetic campus (plugins/vpcframe-synthetic), the location strategy, the offline
# pretrained EfficientNet-Lite0, CPU. Every group option is an entry-point plugin name.
defaults:
  - vpcframe_schema
  - dataset: synthetic
  - strategy: location
  - extractor: efficientnet_lite0
  - trainer: cpu
  - metrics: [sr, nsr, loss, counts, localization]
  - experiment: null
  - _self_
  - override hydra/job_logging: vpcframe

seed: 0

hydra:
  run:
    dir: ${paths.outputs}/runs/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  sweep:
    dir: ${paths.outputs}/multiruns/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
    subdir: ${hydra.job.num}
  job:
    name: vpcframe
    chdir: false
  callbacks:
    mlflow_sweep:
      _target_: vpcframe.tracking.sweep.MlflowSweepCallback
