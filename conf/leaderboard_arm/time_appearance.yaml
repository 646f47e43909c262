# @package _global_
# One arm of experiment=leaderboard: strategy time_appearance, one round.
defaults:
  - override /strategy: time_appearance
