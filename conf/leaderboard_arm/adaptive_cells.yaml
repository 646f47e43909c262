# @package _global_
# One arm of experiment=leaderboard: strategy adaptive_cells, one round.
defaults:
  - override /strategy: adaptive_cells
