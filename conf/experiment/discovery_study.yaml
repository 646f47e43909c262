# @package _global_
# Why iterative discovery does (not) help (issue #26, docs/discovery.md "The study"): the two
# strategies that re-partition with features, 3 rounds at 50 classes (class_target), seeds 0-2,
# on the default world, in 3 arms (conf/discovery_arm/): `cold` (the default: every round from
# the pretrained weights, 1 epoch), `warm_start` (round r from round r-1's backbone) and
# `epochs3` (3 epochs a round): 2 x 3 x 3 = 18 jobs, two at a time.
#   vpcframe -m experiment=discovery_study
# Resumable (tracking.skip_completed). At the end the page (round by round: SR@5, place purity,
# the k-means purity of each round's descriptors, ARI; round 3 against round 1 per arm) is
# written to ${paths.outputs}/DISCOVERY_STUDY.md; elsewhere:
#   vpcframe-results --experiment discovery_study --out docs/DISCOVERY_STUDY.md
defaults:
  - /discovery_arm: cold
  - override /dataset: synthetic
  - override /strategy: location_appearance
  - override /hydra/launcher: joblib
class_target:
  n_classes: 50
discovery:
  rounds: 3
trainer:
  num_threads: 1
  enable_progress_bar: false
plots:
  enabled: false
tracking:
  experiment: discovery_study
  run_name: ${strategy.name} warm_start=${discovery.warm_start} epochs=${trainer.max_epochs} ${dataset.preset} seed=${seed}
  skip_completed: true
  report_at_end: true
  report_group_by: [strategy, discovery.warm_start, trainer.max_epochs]
hydra:
  launcher:
    n_jobs: 2
  sweeper:
    params:
      discovery_arm: cold,warm_start,epochs3
      strategy: location_appearance,appearance_graph
      seed: 0,1,2
  callbacks:
    results_page:
      _target_: vpcframe.report.results_page.ResultsPageCallback
      out: ${paths.outputs}/DISCOVERY_STUDY.md
