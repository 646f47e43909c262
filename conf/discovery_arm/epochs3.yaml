# @package _global_
# One arm of experiment=discovery_study: three epochs of fine-tuning a round (pretrained start).
discovery:
  warm_start: false
trainer:
  max_epochs: 3
