"""How many test images were scored (docs/METHOD.md, section 5: |V| and the number of invalid images)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vpcframe.metrics.context import check_context
from vpcframe.plugins.contracts import EvalContext, Metric, MetricConfig, MetricDisplay


@dataclass
class ValidCountsConfig(MetricConfig):
    """No parameters."""


class ValidCounts(Metric):
    """``n_valid`` = |V| (test images with a ground truth), ``n_invalid`` = the others (no
    training image within the heading and distance limits). Both are counts, as floats."""

    config_class = ValidCountsConfig

    @classmethod
    def display(cls, key: str) -> MetricDisplay | None:
        titles = {"n_valid": "valid test images", "n_invalid": "invalid test images"}
        return MetricDisplay(titles[key], "count") if key in titles else None

    def compute(self, ctx: EvalContext) -> dict[str, float]:
        check_context(ctx)
        n_valid = int(np.count_nonzero(ctx.valid))
        return {"n_valid": float(n_valid), "n_invalid": float(len(ctx.gt_labels) - n_valid)}
