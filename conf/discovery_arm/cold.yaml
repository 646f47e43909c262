# @package _global_
# One arm of experiment=discovery_study: each round fine-tunes from the pretrained weights, one
# epoch a round (docs/discovery.md, the defaults).
discovery:
  warm_start: false
trainer:
  max_epochs: 1
