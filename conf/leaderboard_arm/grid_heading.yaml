# @package _global_
# One arm of experiment=leaderboard: strategy grid_heading, one round.
defaults:
  - override /strategy: grid_heading
