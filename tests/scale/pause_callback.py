"""A Hydra callback for tests/scale/test_sweep_status.py: after each job of a sweep it writes
``$PAUSE_DIR/ended-<n>`` and waits ``$PAUSE_SECONDS``, so that a test can send a real signal
*between* two jobs (``hydra.callbacks.pause._target_=pause_callback.PauseAfterJob``, with this
folder on PYTHONPATH)."""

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
