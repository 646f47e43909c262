"""Logits → the top-k table every prediction path returns (docs/PREDICT.md): ``class_i``,
``score_i`` (softmax), ``x_i``/``y_i`` (the class medoid) for i = 1..k under the ranking rule of
vpcframe/metrics/ranking.py, then ``x``/``y``, the top-1 medoid (what ``test/loc_*`` scores)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from vpcframe.metrics.ranking import top_classes


def topk_frame(logits: np.ndarray, classes: pd.DataFrame, k: int) -> pd.DataFrame:
    """The table for ``(M, C)`` logits; ``classes``: the class table (C rows; k clamped to C)."""
    logits = np.asarray(logits)
    if logits.ndim != 2 or logits.shape[1] != len(classes):
        raise ValueError(f"logits must be (M, {len(classes)}) for {len(classes)} classes, "
                         f"got {logits.shape}")
    top = top_classes(logits, k)
    z = np.asarray(logits, dtype=np.float64)
    z = np.exp(z - z.max(axis=1, keepdims=True))
    probs = np.take_along_axis(z / z.sum(axis=1, keepdims=True), top, axis=1)
    mx, my = classes["medoid_x"].to_numpy()[top], classes["medoid_y"].to_numpy()[top]
    columns: dict[str, np.ndarray] = {}
    for i in range(top.shape[1]):
        columns.update({f"class_{i + 1}": top[:, i], f"score_{i + 1}": probs[:, i],
                        f"x_{i + 1}": mx[:, i], f"y_{i + 1}": my[:, i]})
    return pd.DataFrame({**columns, "x": mx[:, 0], "y": my[:, 0]})


def top_class_matrix(frame: pd.DataFrame) -> np.ndarray:
    """``(M, k)`` int64 of the ``class_1..class_k`` columns of a top-k table."""
    k = sum(1 for c in frame.columns if c.startswith("class_"))
    return frame[[f"class_{i + 1}" for i in range(k)]].to_numpy(dtype=np.int64)
