# @package _global_
# One arm of experiment=leaderboard: strategy appearance_graph, one round.
defaults:
  - override /strategy: appearance_graph
