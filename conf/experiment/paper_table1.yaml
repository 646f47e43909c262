# @package _global_
# The paper's Table 1 on the default synthetic world: its four strategies x 3 seeds at one K
# (12 jobs, two at a time, one torch thread each), then vpcframe-report's table (mean ± std over
# the seeds, one row per strategy) written to <sweep dir>/report and logged to the sweep's parent
# run under report/. The training session's descriptors are extracted once, by the first
# appearance job; every other job reads them from the feature cache.
#   vpcframe -m experiment=paper_table1
# Rerunning the same command after an interruption skips the jobs that already FINISHED
# (tracking.skip_completed=false runs them all again).
# Measured time and sizes: docs/SCALE.md.
defaults:
  - override /dataset: synthetic
  - override /hydra/launcher: joblib
strategy:
  K: 50
trainer:
  max_epochs: 1
  num_threads: 1
  enable_progress_bar: false
plots:
  enabled: false
tracking:
  skip_completed: true
  report_at_end: true
  report_group_by: [strategy]
hydra:
  launcher:
    n_jobs: 2
  sweeper:
    params:
      strategy: time,location,time_appearance,location_appearance
      seed: 0,1,2
