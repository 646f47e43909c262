"""Per-query predictions of the test session, logged with every run, and the evaluation
context rebuilt from them (so that any metric can be scored later without rerunning).

``predictions.csv``: one row per test image in session (time) order: ``image`` (its row in the
test session), ``utime`` (µs), ``true_x``/``true_y`` (metres), ``true_class`` (-1: invalid),
``valid``, the top-k table of vpcframe/serving/topk.py (``class_i``, ``score_i``, ``x_i``,
``y_i``, ``x``, ``y``), ``loc_error_m`` (distance from ``x, y`` to the true position) and
``loc_error_top<k>_m`` (the best of the k candidates), the errors ``test/loc_*`` summarise over
the valid rows. ``test_logits.npy``: the ``(M, C)`` float32 logits themselves (what a metric
such as the loss needs beyond the top k). With the run's ``partition.csv`` they give back the
run's :class:`~vpcframe.plugins.contracts.EvalContext` exactly (:func:`context_from_files`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from vpcframe.plugins.contracts import EvalContext
from vpcframe.serving.topk import topk_frame
from vpcframe.types import Session

PREDICTIONS_ARTIFACT = "predictions.csv"
LOGITS_ARTIFACT = "test_logits.npy"
#: Classes per row of ``predictions.csv``.
PREDICTIONS_TOP_K = 5


def predictions_table(ctx: EvalContext, test: Session, classes: pd.DataFrame,
                      k: int = PREDICTIONS_TOP_K) -> pd.DataFrame:
    """The ``predictions.csv`` table of the module docstring (``classes``: the class table)."""
    top = topk_frame(ctx.logits, classes, k)
    true_xy = np.asarray(test.poses.xy, dtype=np.float64)
    cand = [c for c in top.columns if c.startswith("x_")]
    dist = np.stack([np.hypot(top[f"x_{c[2:]}"] - true_xy[:, 0], top[f"y_{c[2:]}"] - true_xy[:, 1])
                     for c in cand], axis=1)
    head = pd.DataFrame({"image": np.arange(len(test)), "utime": test.poses.utime,
                         "true_x": true_xy[:, 0], "true_y": true_xy[:, 1],
                         "true_class": np.asarray(ctx.gt_labels, dtype=np.int64),
                         "valid": np.asarray(ctx.gt_labels) >= 0})
    errors = pd.DataFrame({"loc_error_m": dist[:, 0], f"loc_error_top{len(cand)}_m": dist.min(1)})
    return pd.concat([head, top, errors], axis=1)


def write_predictions(out_dir: Path, ctx: EvalContext, test: Session,
                      classes: pd.DataFrame) -> list[Path]:
    """Write ``predictions.csv`` and ``test_logits.npy`` into ``out_dir``; return both paths."""
    csv, npy = Path(out_dir) / PREDICTIONS_ARTIFACT, Path(out_dir) / LOGITS_ARTIFACT
    predictions_table(ctx, test, classes).to_csv(csv, index=False)
    np.save(npy, np.asarray(ctx.logits, dtype=np.float32))
    return [csv, npy]


def context_from_files(predictions_csv: Path, logits_npy: Path,
                       partition_csv: Path) -> EvalContext:
    """The run's evaluation context from its ``predictions.csv``, ``test_logits.npy`` and
    ``partition.csv`` (columns ``utime,x,y,yaw,label``). Raises ``ValueError`` naming the file
    when they do not fit together."""
    rows = pd.read_csv(predictions_csv)
    logits = np.load(logits_npy)
    part = pd.read_csv(partition_csv)
    if logits.ndim != 2 or len(logits) != len(rows):
        raise ValueError(f"{logits_npy}: expected ({len(rows)}, C) logits for the {len(rows)} "
                         f"rows of {predictions_csv}, got {logits.shape}")
    labels = part["label"].to_numpy(dtype=np.int64)
    if len(labels) and labels.max() >= logits.shape[1]:
        raise ValueError(f"{partition_csv}: label {labels.max()} but the logits have "
                         f"{logits.shape[1]} classes")
    return EvalContext(
        logits=logits, gt_labels=rows["true_class"].to_numpy(dtype=np.int64),
        class_sizes=np.bincount(labels, minlength=logits.shape[1]),
        train_xy=part[["x", "y"]].to_numpy(dtype=np.float64), train_labels=labels,
        test_xy=rows[["true_x", "true_y"]].to_numpy(dtype=np.float64))
