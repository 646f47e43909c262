# @package _global_
# One arm of experiment=leaderboard: strategy appearance_graph, three discovery rounds (docs/discovery.md).
defaults:
  - override /strategy: appearance_graph
discovery:
  rounds: 3
