"""The class table of a partition (columns :data:`CLASS_COLUMNS`, one row per class, docs/PREDICT.md):
size, centroid and medoid position (metres), circular mean heading (degrees), medoid image."""

from __future__ import annotations

import numpy as np
import pandas as pd

from vpcframe.metrics.medoids import class_medoids
from vpcframe.types import Poses

CLASS_COLUMNS = ("class", "n_images", "centroid_x", "centroid_y", "heading_deg", "medoid_x",
                 "medoid_y", "medoid_index", "medoid_utime")


def class_table(poses: Poses, labels: np.ndarray, n_classes: int) -> pd.DataFrame:
    """The table for training ``poses`` labelled ``labels`` ((N,) int in ``[0, n_classes)``); an
    empty class has ``n_images`` 0, NaN positions and medoid index/utime -1."""
    labels = np.asarray(labels, dtype=np.int64)
    counts = np.bincount(labels, minlength=n_classes)
    sums = [np.bincount(labels, w, n_classes) for w in (*poses.xy.T, np.sin(poses.yaw),
                                                         np.cos(poses.yaw))]
    medoids = class_medoids(poses.xy, labels, n_classes, progress=False)
    with np.errstate(invalid="ignore", divide="ignore"):
        return pd.DataFrame({
            "class": np.arange(n_classes), "n_images": counts, "centroid_x": sums[0] / counts,
            "centroid_y": sums[1] / counts,
            "heading_deg": np.where(counts > 0, np.degrees(np.arctan2(sums[2], sums[3])), np.nan),
            "medoid_x": medoids.xy[:, 0], "medoid_y": medoids.xy[:, 1], "medoid_index": medoids.index,
            "medoid_utime": np.where(medoids.index >= 0, poses.utime[np.maximum(medoids.index, 0)], -1),
        })
