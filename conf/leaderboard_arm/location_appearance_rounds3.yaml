# @package _global_
# One arm of experiment=leaderboard: strategy location_appearance, three discovery rounds (docs/discovery.md).
defaults:
  - override /strategy: location_appearance
discovery:
  rounds: 3
