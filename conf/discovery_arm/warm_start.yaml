# @package _global_
# One arm of experiment=discovery_study: round r >= 2 fine-tunes from round r-1's backbone.
discovery:
  warm_start: true
trainer:
  max_epochs: 1
