# @package _global_
# Optuna searches K (and the number of appearance clusters) of location_appearance, maximising
# tracking.objective (default test/sr_top5). The objective is always returned to be maximised: a
# metric that declares lower is better (MetricDisplay.better) is negated for you, so
# tracking.objective=test/loc_median_m minimises the localization median (as does
# -test/loc_median_m). Each trial is a child run of the study's parent run.
#   vpcframe -m experiment=tune_k
#   vpcframe -m experiment=tune_k hydra.sweeper.n_trials=30 tracking.objective=test/loc_median_m
# For a strategy without n_appearance (time, location, grid_heading, ...) replace the search
# space: vpcframe -m experiment=tune_k strategy=location 'hydra.sweeper.params={strategy.K: "int(interval(10, 200))"}'
defaults:
  - override /strategy: location_appearance
  - override /hydra/sweeper: optuna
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
    sampler:
      seed: 0
    params:
      strategy.K: int(interval(10, 200))
      strategy.n_appearance: int(interval(2, 16))
