"""The class table of a partition: what a prediction needs to turn a class id into a place.

One row per class ``0..C-1`` (columns of :data:`CLASS_COLUMNS`): ``n_images`` (training images
in the class), ``centroid_x``/``centroid_y`` (mean training position, metres), ``heading_deg``
(circular mean of the training yaws, degrees in (-180, 180]), ``medoid_x``/``medoid_y`` (the
medoid of the class's training positions: the position the localization metric scores, see
vpcframe/metrics/localization.py), ``medoid_index`` (its row in the training session, time order)
and ``medoid_utime`` (its timestamp, µs: NCLT names the image file ``<utime>.tiff``).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from vpcframe.metrics.medoids import class_medoids
from vpcframe.types import Poses

CLASS_COLUMNS = ("class", "n_images", "centroid_x", "centroid_y", "heading_deg", "medoid_x",
                 "medoid_y", "medoid_index", "medoid_utime")


def class_table(poses: Poses, labels: np.ndarray, n_classes: int) -> pd.DataFrame:
    """The table of the module docstring for training ``poses`` labelled ``labels`` ((N,) int in
    ``[0, n_classes)``). An empty class has ``n_images`` 0 and NaN positions (index -1)."""
    labels = np.asarray(labels, dtype=np.int64)
    counts = np.bincount(labels, minlength=n_classes).astype(np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        centroid = np.stack([np.bincount(labels, poses.xy[:, i], n_classes) for i in (0, 1)], 1)
        centroid /= counts[:, None]
    sin = np.bincount(labels, np.sin(poses.yaw), n_classes)
    cos = np.bincount(labels, np.cos(poses.yaw), n_classes)
    heading = np.where(counts > 0, np.degrees(np.arctan2(sin, cos)), np.nan)
    medoids = class_medoids(poses.xy, labels, n_classes, progress=False)
    has = medoids.index >= 0
    return pd.DataFrame({
        "class": np.arange(n_classes), "n_images": counts.astype(np.int64),
        "centroid_x": centroid[:, 0], "centroid_y": centroid[:, 1], "heading_deg": heading,
        "medoid_x": medoids.xy[:, 0], "medoid_y": medoids.xy[:, 1],
        "medoid_index": medoids.index,
        "medoid_utime": np.where(has, poses.utime[np.maximum(medoids.index, 0)], -1),
    })
