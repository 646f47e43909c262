"""Logits → the top-k table every prediction path writes (pyfunc model, ``vpcframe-predict``,
the run's ``predictions.csv``, serving), so that they all agree.

Columns, for ``i = 1..k`` (``k`` clamped to the number of classes C): ``class_i`` (int, the
i-th best class under the tie rule of vpcframe/metrics/ranking.py: higher logit first, equal
logits lower class first), ``score_i`` (its softmax probability in [0, 1]), ``x_i``/``y_i`` (the
medoid of that class, metres); then ``x``/``y``, the predicted position: the medoid of the top-1
class, the position ``test/loc_*`` scores. The best-of-k rule of ``test/loc_top<k>_*`` takes,
for each image, the candidate among ``(x_i, y_i)`` nearest to the true position.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from vpcframe.metrics.ranking import top_classes


def softmax(logits: np.ndarray) -> np.ndarray:
    """Row-wise softmax of ``(M, C)`` logits, float64."""
    z = np.asarray(logits, dtype=np.float64)
    z = np.exp(z - z.max(axis=1, keepdims=True))
    return z / z.sum(axis=1, keepdims=True)


def topk_frame(logits: np.ndarray, classes: pd.DataFrame, k: int) -> pd.DataFrame:
    """The module's table for ``(M, C)`` logits; ``classes`` is the class table
    (vpcframe/serving/classes.py, ``C`` rows in class order)."""
    logits = np.asarray(logits)
    if logits.ndim != 2 or logits.shape[1] != len(classes):
        raise ValueError(f"logits must be (M, {len(classes)}) for {len(classes)} classes, "
                         f"got {logits.shape}")
    top = top_classes(logits, k)
    probs = np.take_along_axis(softmax(logits), top, axis=1)
    mx, my = classes["medoid_x"].to_numpy()[top], classes["medoid_y"].to_numpy()[top]
    columns: dict[str, np.ndarray] = {}
    for i in range(top.shape[1]):
        columns.update({f"class_{i + 1}": top[:, i], f"score_{i + 1}": probs[:, i],
                        f"x_{i + 1}": mx[:, i], f"y_{i + 1}": my[:, i]})
    columns.update({"x": mx[:, 0], "y": my[:, 0]})
    return pd.DataFrame(columns)


def top_class_matrix(frame: pd.DataFrame) -> np.ndarray:
    """``(M, k)`` int64 of the ``class_1..class_k`` columns of a top-k table."""
    k = sum(1 for c in frame.columns if c.startswith("class_"))
    return frame[[f"class_{i + 1}" for i in range(k)]].to_numpy(dtype=np.int64)
