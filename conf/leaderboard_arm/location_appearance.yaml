# @package _global_
# One arm of experiment=leaderboard: strategy location_appearance, one round.
defaults:
  - override /strategy: location_appearance
