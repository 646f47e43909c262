# @package _global_
# One arm of experiment=leaderboard: strategy location, one round.
defaults:
  - override /strategy: location
