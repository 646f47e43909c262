"""The value a job returns to a Hydra sweeper (``tracking.objective``).

An objective is a metric key as logged to MLflow (``test/sr_top5``): the returned value is always
one to *maximise*, so sweepers (Optuna) are configured with ``direction: maximize`` whatever the
metric. A metric whose plugin declares that lower is better (``MetricDisplay.better="lower"``:
``test/loss``, ``test/loc_median_m``) is negated for you; a leading ``-`` negates explicitly
(``-test/loc_median_m``, as before) and wins over the declaration.
"""

from __future__ import annotations

import logging
import re
from dataclasses import dataclass
from typing import Any, Mapping

log = logging.getLogger(__name__)

#: The default objective: top-5 success rate on the test session.
DEFAULT_OBJECTIVE = "test/sr_top5"

_KEY = re.compile(r"^[A-Za-z0-9_.]+(/[A-Za-z0-9_.]+)+$")


@dataclass(frozen=True)
class Objective:
    """A parsed objective: ``metric`` (a logged key) and ``sign`` (+1 or -1)."""

    metric: str
    sign: int
    #: The sign comes from the metric's declared direction (lower is better), not a ``-``.
    declared: bool = False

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
        if self.declared:
            return f"{self.metric} (lower is better: negated)"
        return ("-" if self.sign < 0 else "") + self.metric


def parse_objective(text: str, metrics: Any = ()) -> Objective:
    """Parse ``tracking.objective`` (``"test/sr_top5"``, ``"test/loss"``, ``"-test/loc_median_m"``).

    ``metrics``: the run's metric plugins (the ``metrics`` config section, or their names); an
    unsigned ``test/<key>`` that one of them declares lower-is-better gets ``sign = -1``.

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
    if sign > 0 and metric_direction(metric, metrics) == "lower":
        return Objective(metric, -1, declared=True)
    return Objective(metric, sign)


def metric_direction(metric: str, metrics: Any) -> str:
    """``"higher"``, ``"lower"`` or ``""``: what the first of the metric plugins ``metrics``
    (a config section ``{entry: {name: ...}}`` or names) declares for the logged key ``metric``."""
    from vpcframe.plugins.registry import PluginError, get_registry

    prefix, _, key = metric.partition("/")
    if prefix != "test":
        return ""
    items = metrics.values() if hasattr(metrics, "values") else metrics
    for item in items:
        name = item.get("name") if hasattr(item, "get") else item
        try:
            display = get_registry().load("metric", str(name)).display(key)
        except PluginError:
            continue
        if display is not None:
            return display.better
    return ""
