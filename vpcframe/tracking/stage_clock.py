"""The run's progress on the log: ``[i/n] stage`` lines with the seconds since the run started.

:func:`vpcframe.pipeline.run_experiment` logs the stages up to ``evaluate``;
:meth:`vpcframe.tracking.recorder.RunRecorder.finished` the last one and the closing
``done in ...`` line, from the same start time (:attr:`StageClock.t0`).
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

#: The lines keep the logger name they have always had (``[vpcframe.pipeline][INFO] - [1/7] ...``).
log = logging.getLogger("vpcframe.pipeline")


class StageClock:
    """Logs ``[i/n] stage`` lines with elapsed seconds (progress of the whole run).

    Args:
        t0: ``time.perf_counter()`` at the start of the run (default: now).
    """

    STAGES = ("load sessions", "appearance features", "partition", "ground truth",
              "fine-tune", "evaluate", "plots and artifacts")

    def __init__(self, t0: float | None = None) -> None:
        self.t0 = time.perf_counter() if t0 is None else t0

    def elapsed(self) -> float:
        """Seconds since :attr:`t0`."""
        return time.perf_counter() - self.t0

    def start(self, stage: str, note: str = "") -> None:
        """Log ``[i/n] <stage>[, <note>] (t=<s>s)``; ``stage`` is one of :attr:`STAGES`."""
        i = self.STAGES.index(stage) + 1
        log.info("[%d/%d] %s%s (t=%.0fs)", i, len(self.STAGES), stage, f", {note}" if note else "",
                 self.elapsed())

    def done(self, job_dir: Path) -> None:
        """Log the run's last line, ``done in <s>s; outputs in <job_dir>``."""
        log.info("done in %.0fs; outputs in %s", self.elapsed(), job_dir)
