"""Localization error: a metric that is fair across partitions (beyond the paper, docs/METHOD.md section 5).

Each class is mapped to a position, the medoid of its training images' positions
(:mod:`vpcframe.metrics.medoids`). A test image's error is the Euclidean distance in metres from
the medoid of its predicted (top-1) class to its true position. The "best of X" error is the
smallest such distance over its X best classes (X = ``best_of``, clamped to the number of
classes), what a robot that re-checks a few hypotheses would get.

Scored over the valid test images V only, like SR and NSR, so all metrics of a run describe
the same images (invalid images do have a true position, but no ground-truth class; they are
counted by ``counts``). Ties in scores: lower class index first (:mod:`vpcframe.metrics.ranking`).
With no valid test image every value is NaN.

Keys (shares in [0, 1], medians in metres), for the default thresholds:
``loc_median_m``, ``loc_within_5m``, ``loc_within_10m``, ``loc_within_18m``, ``loc_within_25m``,
and ``loc_top5_median_m``, ``loc_top5_within_<t>m`` for the best of the top 5. A threshold is
written with ``format(t, "g")`` (``5.0`` → ``5``, ``2.5`` → ``2.5``). "Within t" means
error <= t.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import List

import numpy as np

from vpcframe.metrics.context import context_medoids, context_top_classes
from vpcframe.plugins.contracts import EvalContext, Metric, MetricConfig, MetricDisplay
from vpcframe.validation import check_int, is_real


@dataclass
class LocalizationConfig(MetricConfig):
    """``thresholds_m``: distances in metres for the ``loc_within_<t>m`` shares (distinct, > 0);
    ``best_of``: X of the best-of-top-X error (>= 1)."""

    thresholds_m: List[float] = field(default_factory=lambda: [5.0, 10.0, 18.0, 25.0])
    best_of: int = 5

    def __post_init__(self) -> None:
        prefix = f"metrics.{self.name or 'localization'}"
        values = list(self.thresholds_m)
        if (
            not values
            or not all(is_real(t) and math.isfinite(t) and t > 0 for t in values)
            or len({float(t) for t in values}) != len(values)
        ):
            raise ValueError(
                f"{prefix}.thresholds_m must be a non-empty list of distinct finite numbers > 0 "
                f"(metres), got {self.thresholds_m!r}"
            )
        check_int(f"{prefix}.best_of", self.best_of, 1)


def threshold_key(threshold_m: float) -> str:
    """The ``<t>`` of ``loc_within_<t>m``: ``5.0`` → ``"5"``, ``2.5`` → ``"2.5"``."""
    return format(float(threshold_m), "g")


def localization_errors(ctx: EvalContext, best_of: int = 1) -> np.ndarray:
    """Error in metres of each valid test image (in test order, ``(|V|,)`` float64).

    ``best_of=1``: distance from the predicted class's medoid to the true position;
    ``best_of=X``: the smallest such distance over the X best classes (clamped to C).
    """
    return candidate_errors(ctx, best_of).min(axis=1)


def candidate_errors(ctx: EvalContext, k: int) -> np.ndarray:
    """``(|V|, min(k, C))`` float64 metres: for each valid test image, the distance from the
    medoid of each of its ``k`` best classes (best first) to its true position."""
    valid = ctx.valid
    predicted = context_top_classes(ctx, k)[valid]
    true_xy = np.asarray(ctx.test_xy, dtype=np.float64)[valid][:, None, :]
    offsets = context_medoids(ctx).xy[predicted] - true_xy
    return np.hypot(offsets[..., 0], offsets[..., 1])


def error_summary(errors: np.ndarray, thresholds_m: List[float], prefix: str) -> dict[str, float]:
    """``{prefix}median_m`` and ``{prefix}within_<t>m`` (share with error <= t) of ``errors``."""
    empty = len(errors) == 0
    out = {f"{prefix}median_m": float("nan") if empty else float(np.median(errors))}
    for t in thresholds_m:
        share = float("nan") if empty else float(np.mean(errors <= t))
        out[f"{prefix}within_{threshold_key(t)}m"] = share
    return out


class LocalizationError(Metric):
    """Median error and shares within thresholds, for the top-1 class and the best of the top
    ``best_of`` (see the module docstring for keys and conventions)."""

    config_class = LocalizationConfig

    @classmethod
    def display(cls, key: str) -> MetricDisplay | None:
        match = re.fullmatch(r"loc_(?:top(\d+)_)?(median_m|within_(.+)m)", key)
        if not match:
            return None
        best = f"best of {match[1]} " if match[1] else ""
        if match[2] == "median_m":
            return MetricDisplay(f"loc. {best}median", "metres", 1, better="lower")
        return MetricDisplay(f"loc. {best}≤ {match[3]} m", "share", 1, better="higher")

    def compute(self, ctx: EvalContext) -> dict[str, float]:
        thresholds = list(self.config.thresholds_m)
        best_of = self.config.best_of
        errors = candidate_errors(ctx, best_of)
        out = error_summary(errors[:, 0], thresholds, "loc_")
        out.update(error_summary(errors.min(axis=1), thresholds, f"loc_top{best_of}_"))
        return out
