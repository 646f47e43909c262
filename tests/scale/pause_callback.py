"""Hydra callbacks for the scale tests (``hydra.callbacks.<name>._target_=pause_callback.<Class>``,
with this folder on PYTHONPATH; they run where the job runs: this process, a joblib worker, a
submitit process).

- :class:`PauseAfterJob` (tests/scale/test_sweep_status.py): after each job of a sweep it writes
  ``$PAUSE_DIR/ended-<n>`` and waits ``$PAUSE_SECONDS``, so that a test can send a real signal
  *between* two jobs.
- :class:`SlowJob` (tests/scale/test_optuna.py): job ``n`` first sleeps ``$SLOW_JOB_<n>``
  seconds (unset: 0), so that jobs of unequal durations are in flight together.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback


class PauseAfterJob(Callback):
    def on_job_end(self, config: Any, job_return: Any, **kwargs: Any) -> None:
        folder = Path(os.environ["PAUSE_DIR"])
        (folder / f"ended-{config.hydra.job.num}").write_text("")
        time.sleep(float(os.environ.get("PAUSE_SECONDS", "60")))


class SlowJob(Callback):
    def on_job_start(self, config: Any, **kwargs: Any) -> None:
        time.sleep(float(os.environ.get(f"SLOW_JOB_{config.hydra.job.num}", "0")))
