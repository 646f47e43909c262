# @package _global_
# One arm of experiment=leaderboard: strategy time, one round.
defaults:
  - override /strategy: time
