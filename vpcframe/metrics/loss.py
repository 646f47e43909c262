"""Test cross-entropy of the classifier (docs/METHOD.md, section 5: ``loss``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vpcframe.metrics.context import check_context
from vpcframe.plugins.contracts import EvalContext, Metric, MetricConfig, MetricDisplay

#: Rows of logits converted to float64 at once.
_BLOCK_ROWS = 4096


@dataclass
class CrossEntropyConfig(MetricConfig):
    """No parameters: the loss is the plain (unsmoothed) cross-entropy."""


def cross_entropy(logits: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """Per-row cross-entropy ``-log softmax(logits)[label]`` in nats (natural log).

    Args:
        logits: ``(M, C)`` finite scores.
        labels: ``(M,)`` int in ``[0, C)``.

    Returns:
        ``(M,)`` float64, each >= 0. Computed in float64 with the max subtracted, so large
        logits do not overflow.
    """
    logits = np.asarray(logits)
    labels = np.asarray(labels, dtype=np.int64)
    out = np.empty(len(labels))
    for start in range(0, len(labels), _BLOCK_ROWS):
        scores = logits[start : start + _BLOCK_ROWS].astype(np.float64)
        top = scores.max(axis=1, keepdims=True)
        log_norm = top[:, 0] + np.log(np.exp(scores - top).sum(axis=1))
        picked = scores[np.arange(len(scores)), labels[start : start + _BLOCK_ROWS]]
        out[start : start + _BLOCK_ROWS] = log_norm - picked
    return out


class CrossEntropy(Metric):
    """``loss``: mean over the valid test images V of the cross-entropy (natural log) of the
    softmax of the logits at the ground-truth class; NaN when V is empty."""

    config_class = CrossEntropyConfig

    @classmethod
    def display(cls, key: str) -> MetricDisplay | None:
        if key != "loss":
            return None
        return MetricDisplay("Loss", "value", 2, "test cross-entropy [nats]", better="lower")

    def compute(self, ctx: EvalContext) -> dict[str, float]:
        check_context(ctx)
        valid = ctx.valid
        losses = cross_entropy(ctx.logits[valid], ctx.gt_labels[valid])
        return {"loss": float(losses.mean()) if len(losses) else float("nan")}
