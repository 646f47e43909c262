"""One row of facts per class: how big it is, how well it is recognised, where it is."""

from __future__ import annotations

import numpy as np
import pandas as pd

from vpcframe.metrics.context import check_context, context_gt_ranks, context_medoids
from vpcframe.metrics.ranking import clamp_topk
from vpcframe.plugins.contracts import EvalContext

#: Columns of :func:`per_class_table`, in order.
PER_CLASS_COLUMNS = ["label", "size", "n_test", "sr_top1", "sr_top5", "medoid_x", "medoid_y"]


def per_class_table(ctx: EvalContext) -> pd.DataFrame:
    """A ``(C, 7)`` table with one row per class, in label order (logged as ``per_class.csv``).

    Columns: ``label`` (0..C-1); ``size`` (training images of the class); ``n_test`` (valid
    test images whose ground truth is the class); ``sr_top1`` / ``sr_top5`` (SR@1 / SR@5 over
    those test images, NaN where ``n_test`` is 0; X clamped to C, ties as in
    :mod:`vpcframe.metrics.ranking`); ``medoid_x`` / ``medoid_y`` (metres, the class medoid).
    """
    check_context(ctx)
    n_classes = ctx.logits.shape[1]
    valid = ctx.valid
    gt = ctx.gt_labels[valid]
    ranks = context_gt_ranks(ctx)[valid]
    n_test = np.bincount(gt, minlength=n_classes)
    medoids = context_medoids(ctx)
    table = {
        "label": np.arange(n_classes, dtype=np.int64),
        "size": np.asarray(ctx.class_sizes, dtype=np.int64),
        "n_test": n_test.astype(np.int64),
    }
    with np.errstate(invalid="ignore", divide="ignore"):
        for x in (1, 5):
            hit = (ranks < clamp_topk(x, n_classes)).astype(np.float64)
            hits = np.bincount(gt, weights=hit, minlength=n_classes)
            table[f"sr_top{x}"] = np.where(n_test > 0, hits / n_test, np.nan)
    table["medoid_x"] = medoids.xy[:, 0]
    table["medoid_y"] = medoids.xy[:, 1]
    return pd.DataFrame(table, columns=PER_CLASS_COLUMNS)
