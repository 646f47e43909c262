"""The test session's per-query predictions (``predictions.csv``, columns in docs/PREDICT.md)
and logits (``test_logits.npy``), and the evaluation context rebuilt from them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from vpcframe.plugins.contracts import EvalContext
from vpcframe.serving.topk import topk_frame
from vpcframe.types import Session

PREDICTIONS_ARTIFACT, LOGITS_ARTIFACT = "predictions.csv", "test_logits.npy"


def predictions_table(ctx: EvalContext, test: Session, classes: pd.DataFrame,
                      k: int = 5) -> pd.DataFrame:
    """One row per test image (session order): identity, truth, the top-k table and the
    localization errors (metres) of the top-1 class and of the best of the top k."""
    top = topk_frame(ctx.logits, classes, k)
    xy = np.asarray(test.poses.xy, dtype=np.float64)
    k = sum(1 for c in top.columns if c.startswith("class_"))
    dist = np.stack([np.hypot(top[f"x_{i}"] - xy[:, 0], top[f"y_{i}"] - xy[:, 1])
                     for i in range(1, k + 1)], axis=1)
    gt = np.asarray(ctx.gt_labels, dtype=np.int64)
    head = pd.DataFrame({"image": np.arange(len(test)), "utime": test.poses.utime,
                         "true_x": xy[:, 0], "true_y": xy[:, 1], "true_class": gt, "valid": gt >= 0})
    return pd.concat([head, top, pd.DataFrame({"loc_error_m": dist[:, 0],
                                               f"loc_error_top{k}_m": dist.min(axis=1)})], axis=1)


def write_predictions(out_dir: Path, ctx: EvalContext, test: Session,
                      classes: pd.DataFrame) -> list[Path]:
    """Write ``predictions.csv`` and ``test_logits.npy`` into ``out_dir``; return both paths."""
    csv, npy = Path(out_dir) / PREDICTIONS_ARTIFACT, Path(out_dir) / LOGITS_ARTIFACT
    predictions_table(ctx, test, classes).to_csv(csv, index=False)
    np.save(npy, np.asarray(ctx.logits, dtype=np.float32))
    return [csv, npy]


def context_from_files(predictions_csv: Path, logits_npy: Path, partition_csv: Path) -> EvalContext:
    """The run's evaluation context from its ``predictions.csv``, ``test_logits.npy`` and
    ``partition.csv``; ``ValueError`` naming the file when they do not fit together."""
    rows, logits, part = pd.read_csv(predictions_csv), np.load(logits_npy), pd.read_csv(partition_csv)
    labels = part["label"].to_numpy(dtype=np.int64)
    if logits.ndim != 2 or len(logits) != len(rows):
        raise ValueError(f"{logits_npy}: expected ({len(rows)}, C) logits, got {logits.shape}")
    if len(labels) and labels.max() >= logits.shape[1]:
        raise ValueError(f"{partition_csv}: label {labels.max()} >= {logits.shape[1]} classes")
    return EvalContext(
        logits=logits, gt_labels=rows["true_class"].to_numpy(dtype=np.int64),
        class_sizes=np.bincount(labels, minlength=logits.shape[1]),
        train_xy=part[["x", "y"]].to_numpy(dtype=np.float64), train_labels=labels,
        test_xy=rows[["true_x", "true_y"]].to_numpy(dtype=np.float64))
