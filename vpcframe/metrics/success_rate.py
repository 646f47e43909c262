"""Success rate (SR@X) and normalized success rate (NSR@X) of docs/METHOD.md (section 5).

With V the valid test images, gt_n the ground-truth class of image n, top_X(n) its X best
classes and |C(c)| the number of training images of class c:

* SR@X  = (1/|V|) · Σ_{n∈V} [gt_n ∈ top_X(n)]
* NSR@X = (1/|V|) · Σ_{n∈V} [gt_n ∈ top_X(n)] / |C(gt_n)|

Both lie in [0, 1] (NSR ≤ 1 / min class size). Invalid test images are left out. X larger than
the number of classes C is clamped to C (the key keeps the requested X). Ties in scores are
broken by class index, lower first (:mod:`vpcframe.metrics.ranking`). With no valid test image
the values are NaN.
"""

from __future__ import annotations

import re
from abc import abstractmethod
from dataclasses import dataclass, field
from typing import ClassVar, List

import numpy as np

from vpcframe.metrics.context import context_gt_ranks
from vpcframe.metrics.ranking import clamp_topk
from vpcframe.plugins.contracts import EvalContext, Metric, MetricConfig, MetricDisplay


def validate_topk(topk: List[int], param: str) -> None:
    """Raise :class:`ValueError` unless ``topk`` is a non-empty list of distinct ints >= 1."""
    values = list(topk) if not isinstance(topk, (str, bytes)) else None
    if (
        not values
        or any(isinstance(x, bool) or not isinstance(x, (int, np.integer)) or x < 1 for x in values)
        or len(set(values)) != len(values)
    ):
        raise ValueError(
            f"{param} must be a non-empty list of distinct integers >= 1, got {topk!r}"
        )


@dataclass
class TopKConfig(MetricConfig):
    """``topk``: the X of every SR@X / NSR@X reported (keys ``<metric>_top<X>``)."""

    topk: List[int] = field(default_factory=lambda: [1, 5])
    default_name: ClassVar[str] = ""

    def __post_init__(self) -> None:
        validate_topk(self.topk, f"metrics.{self.name or self.default_name}.topk")


@dataclass
class SuccessRateConfig(TopKConfig):
    default_name: ClassVar[str] = "sr"


@dataclass
class NormalizedSuccessRateConfig(TopKConfig):
    default_name: ClassVar[str] = "nsr"


class _TopKRate(Metric):
    """A weighted share of valid test images whose ground-truth class ranks within the top X:
    keys ``<prefix>_top<X>`` for each X in ``topk`` (see :func:`_rates`)."""

    prefix: ClassVar[str]
    #: Digits the report shows (of the percentage).
    digits: ClassVar[int]

    @classmethod
    def display(cls, key: str) -> MetricDisplay | None:
        match = re.fullmatch(rf"{cls.prefix}_top(\d+)", key)
        return (MetricDisplay(f"top-{match[1]} {cls.prefix.upper()}", "share", cls.digits, better="higher")
                if match else None)

    def compute(self, ctx: EvalContext) -> dict[str, float]:
        valid = ctx.valid
        ranks = context_gt_ranks(ctx)[valid]
        return _rates(ranks, self.weights(ctx, valid), self.config.topk, ctx.logits.shape[1], self.prefix)

    @abstractmethod
    def weights(self, ctx: EvalContext, valid: np.ndarray) -> np.ndarray:
        """``(|V|,)`` float64 weight of each valid test image."""


class SuccessRate(_TopKRate):
    """SR@X for each X in ``topk``: keys ``sr_top<X>`` (a share in [0, 1], over V)."""

    config_class = SuccessRateConfig
    prefix = "sr"
    digits = 1

    def weights(self, ctx: EvalContext, valid: np.ndarray) -> np.ndarray:
        return np.ones(int(np.count_nonzero(valid)))


class NormalizedSuccessRate(_TopKRate):
    """NSR@X for each X in ``topk``: keys ``nsr_top<X>`` (over V, weights 1/|C(gt)|)."""

    config_class = NormalizedSuccessRateConfig
    prefix = "nsr"
    digits = 3

    def weights(self, ctx: EvalContext, valid: np.ndarray) -> np.ndarray:
        return 1.0 / np.asarray(ctx.class_sizes, dtype=np.float64)[ctx.gt_labels[valid]]


def _rates(
    ranks: np.ndarray, weights: np.ndarray, topk: List[int], n_classes: int, prefix: str
) -> dict[str, float]:
    """``{"<prefix>_top<X>": mean over V of [rank < X] · weight}``, NaN when V is empty."""
    out = {}
    for x in topk:
        hits = ranks < clamp_topk(x, n_classes)
        out[f"{prefix}_top{x}"] = float(np.mean(hits * weights)) if len(ranks) else float("nan")
    return out
