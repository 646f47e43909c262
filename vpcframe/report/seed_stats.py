"""Summaries over seeds for the results page (``vpcframe/report/results_page.py``)."""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from scipy import stats


def interval(values: Sequence[float]) -> tuple[float, float]:
    """Mean and the half-width of its 95 % t-interval (NaN half-width for < 2 values)."""
    x = np.asarray([v for v in values if not math.isnan(v)], dtype=float)
    if len(x) == 0:
        return math.nan, math.nan
    if len(x) < 2:
        return float(x.mean()), math.nan
    return float(x.mean()), float(stats.t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / math.sqrt(len(x)))


def target_label(target: float) -> str:
    """``class_target.n_classes`` as a table cell: the integer, or ``–`` when not set (NaN)."""
    return "–" if math.isnan(target) else str(int(target))
