# @package _global_
# The quick smoke run: tiny synthetic world, one epoch.
defaults:
  - override /dataset: synthetic
dataset:
  preset: tiny
trainer:
  max_epochs: 1
