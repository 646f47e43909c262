"""The value a job returns to a Hydra sweeper (``tracking.objective``).

An objective is a metric key as logged to MLflow (``test/sr_top5``), optionally preceded by
``-`` to negate it (``-test/loc_median_m``): the returned value is always one to *maximise*, so
sweepers (Optuna) are configured with ``direction: maximize`` whatever the metric.
"""

from __future__ import annotations

import logging
import re
from dataclasses import dataclass
from typing import Mapping

log = logging.getLogger(__name__)

#: The default objective: top-5 success rate on the test session.
DEFAULT_OBJECTIVE = "test/sr_top5"

_KEY = re.compile(r"^[A-Za-z0-9_.]+(/[A-Za-z0-9_.]+)+$")


@dataclass(frozen=True)
class Objective:
    """A parsed objective: ``metric`` (a logged key) and ``sign`` (+1 or -1)."""

    metric: str
    sign: int

    def value(self, metrics: Mapping[str, float]) -> float | None:
        """``sign * metrics[metric]``, or ``None`` with a warning naming the metric and the
        logged keys when the run did not log ``metric`` (a sweeper then fails that trial). The
        value is logged (``objective <text> = <value>``)."""
        if self.metric not in metrics:
            logged = ", ".join(sorted(k for k in metrics if "/" in k)) or "none"
            log.warning("tracking.objective: metric %r was not logged by this run (logged: %s); "
                        "enable the metric plugin that computes it or choose another",
                        self.metric, logged)
            return None
        value = self.sign * float(metrics[self.metric])
        log.info("objective %s = %.9g (returned to the sweeper)", self.text, value)
        return value

    @property
    def text(self) -> str:
        """The objective as written in the config (``-test/loc_median_m``)."""
        return ("-" if self.sign < 0 else "") + self.metric


def parse_objective(text: str) -> Objective:
    """Parse ``tracking.objective`` (``"test/sr_top5"``, ``"-test/loc_median_m"``).

    Raises:
        ValueError: not a metric key of the form ``prefix/name`` with an optional leading ``-``.
    """
    raw = str(text).strip()
    sign = -1 if raw.startswith("-") else 1
    metric = raw[1:].strip() if sign < 0 else raw
    if not _KEY.match(metric):
        raise ValueError(
            f"tracking.objective: expected a logged metric key such as 'test/sr_top5', "
            f"optionally negated as '-test/loc_median_m', got {text!r}"
        )
    return Objective(metric, sign)
