"""``rank``: where the true class ranks among the classifier's scores, over the valid images."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vpcframe.api import PLUGIN_API_VERSION, EvalContext, Metric, MetricConfig, MetricDisplay, check_int


@dataclass
class RankConfig(MetricConfig):
    """``within``: the rank threshold of ``rank_within_<within>`` (>= 1)."""

    within: int = 3

    def __post_init__(self) -> None:
        check_int("metrics.rank.within", self.within, 1)


class RankMetric(Metric):
    """``rank_median``: median 1-based rank of the true class (1 = top-1 hit);
    ``rank_within_<n>``: share of valid test images whose true class ranks ``<= n``.
    Invalid test images (``gt_labels == -1``) are left out; NaN when none is valid."""

    config_class = RankConfig
    plugin_api_version = PLUGIN_API_VERSION

    @classmethod
    def display(cls, key: str) -> MetricDisplay | None:
        if key == "rank_median":
            return MetricDisplay("median rank", "value", 1, better="lower")
        if key.startswith("rank_within_"):
            return MetricDisplay(f"rank ≤ {key.rsplit('_', 1)[1]}", "share", 1, better="higher")
        return None

    def compute(self, ctx: EvalContext) -> dict[str, float]:
        valid = ctx.valid
        logits = np.asarray(ctx.logits, dtype=np.float64)[valid]
        truth = ctx.gt_labels[valid]
        within = f"rank_within_{self.config.within}"
        if len(truth) == 0:
            return {"rank_median": float("nan"), within: float("nan")}
        true_score = logits[np.arange(len(truth)), truth]
        ranks = 1 + (logits > true_score[:, None]).sum(axis=1)
        return {"rank_median": float(np.median(ranks)),
                within: float(np.mean(ranks <= self.config.within))}
