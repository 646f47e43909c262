# @package _global_
# The results page (issue #26, docs/RESULTS.md): the 7 built-in strategies, and 3 discovery
# rounds for location_appearance and appearance_graph (9 arms, conf/leaderboard_arm/), each at
# 50 and 100 classes (class_target, docs/strategies.md), seeds 0-2, on the default world and the
# `revisits` world (docs/data_synthetic.md): 9 x 2 x 3 x 2 = 108 jobs, two at a time.
#   vpcframe -m experiment=leaderboard
# Rerunning the same command resumes it (tracking.skip_completed). At the end the results page
# is written from every finished run of the MLflow experiment `leaderboard` to
# ${paths.outputs}/RESULTS.md and logged to the sweep's parent run; to write it elsewhere:
#   vpcframe-results --experiment leaderboard --out docs/RESULTS.md
defaults:
  - /leaderboard_arm: time
  - override /dataset: synthetic
  - override /hydra/launcher: joblib
class_target:
  n_classes: 50
trainer:
  max_epochs: 1
  num_threads: 1
  enable_progress_bar: false
plots:
  enabled: false
tracking:
  experiment: leaderboard
  # (the default name would list the arm, which is a config group choice, not a key)
  run_name: ${strategy.name} rounds=${discovery.rounds} classes=${class_target.n_classes} ${dataset.preset} seed=${seed}
  skip_completed: true
  report_at_end: true
  report_group_by: [dataset.preset, strategy, discovery.rounds, class_target.n_classes]
hydra:
  launcher:
    n_jobs: 2
  sweeper:
    params:
      leaderboard_arm: time,location,time_appearance,location_appearance,grid_heading,adaptive_cells,appearance_graph,location_appearance_rounds3,appearance_graph_rounds3
      class_target.n_classes: 50,100
      seed: 0,1,2
      dataset.preset: default,revisits
  callbacks:
    results_page:
      _target_: vpcframe.report.results_page.ResultsPageCallback
      out: ${paths.outputs}/RESULTS.md
