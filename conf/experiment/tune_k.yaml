# @package _global_
# Optuna searches K (and the number of appearance clusters) of location_appearance, maximising
# tracking.objective (default test/sr_top5). The objective is always returned to be maximised: a
# metric that declares lower is better (MetricDisplay.better) is negated for you, so
# tracking.objective=test/loc_median_m minimises the localization median (as does
# -test/loc_median_m). Each trial is a child run of the study's parent run.
#   vpcframe -m experiment=tune_k
#   vpcframe -m experiment=tune_k hydra.sweeper.n_trials=30 tracking.objective=test/loc_median_m
# The sweeper is hydra/sweeper=vpc_optuna (plugins/vpcframe-optuna-sweeper, docs/SCALE.md "Optuna"):
#   # a persistent study: rerun the same command to resume it, or start it in several shells
#   vpcframe -m experiment=tune_k hydra.sweeper.storage=sqlite:////abs/path/optuna.db
#   # prune on the per-epoch validation loss
#   vpcframe -m experiment=tune_k trainer.max_epochs=10 hydra.sweeper.pruner.name=median
# For a strategy without n_appearance (time, location, grid_heading, ...) replace the search
# space: vpcframe -m experiment=tune_k strategy=location hydra.sweeper.params=null 'strategy.K=int(interval(10, 200))'
defaults:
  - override /strategy: location_appearance
  - override /hydra/sweeper: vpc_optuna
trainer:
  max_epochs: 1
tracking:
  objective: test/sr_top5
hydra:
  sweeper:
    direction: maximize
    study_name: tune_k
    n_trials: 12
    n_jobs: 1
    monitor: -val/loss
    sampler:
      name: tpe
      seed: 0
    pruner:
      name: none
    params:
      strategy.K: int(interval(10, 200))
      strategy.n_appearance: int(interval(2, 16))
