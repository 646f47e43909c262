"""What happens to classes with too few images in the cell strategies (``merge`` or ``drop``).

The strategy contract labels every training image exactly once, so neither mode leaves an image
out; they differ in granularity:

* ``merge``: a small class is absorbed *as a whole* into the kept class whose centroid is
  nearest to its centroid;
* ``drop``: the small class is dissolved and *each of its images* takes the class of the nearest
  kept image, as a test image takes the class of its nearest training image in the ground truth.

"Nearest" is measured in the pose embedding of :func:`pose_points`, where a difference of one
heading sector costs about ``sector_cost_m`` metres: a small class joins a nearby class facing
the same way rather than the opposite direction of the same street, and never a same-direction
class hundreds of metres away when a class next to it faces a neighbouring sector.
"""

from __future__ import annotations

import math

import numpy as np

from vpcframe.strategies.base import key
from vpcframe.strategies.labels import relabel_first_appearance

#: Values of the ``small_classes`` option.
SMALL_CLASS_MODES = ("merge", "drop")


def pose_points(xy: np.ndarray, yaw: np.ndarray, sector_cost_m: float, alpha_deg: float) -> np.ndarray:
    """``(N, 4)`` float64 ``(x, y, s·cos yaw, s·sin yaw)`` in metres.

    ``s = sector_cost_m / (2 sin(alpha/2))``, so two headings one sector (``alpha_deg``) apart
    are ``sector_cost_m`` apart; with ``alpha_deg >= 360`` (no heading sectors) ``s = 0``.
    """
    scale = 0.0 if alpha_deg >= 360.0 else sector_cost_m / (2.0 * math.sin(math.radians(alpha_deg) / 2.0))
    yaw = np.asarray(yaw, dtype=np.float64)
    return np.column_stack([np.asarray(xy, dtype=np.float64), scale * np.cos(yaw), scale * np.sin(yaw)])


def absorb_small_classes(
    labels: np.ndarray, points: np.ndarray, min_size: int, mode: str, param: str
) -> np.ndarray:
    """Relabel the images of classes with fewer than ``min_size`` images.

    Args:
        labels: ``(N,)`` int64 contiguous labels.
        points: ``(N, d)`` float64 pose embedding (see :func:`pose_points`).
        min_size: classes smaller than this are absorbed.
        mode: ``"merge"`` or ``"drop"`` (see the module docstring).
        param: the config key of ``min_size``, for the error message.

    Returns:
        ``(N,)`` int64 labels contiguous ``0..C'-1`` (C' = number of kept classes), numbered by
        first appearance.

    Raises:
        ValueError: if no class has ``min_size`` images (naming ``param``).
    """
    if mode not in SMALL_CLASS_MODES:
        raise ValueError(f"mode must be one of {SMALL_CLASS_MODES}, got {mode!r}")
    sizes = np.bincount(labels)
    kept = sizes >= min_size
    if kept.all():
        return labels
    if not kept.any():
        raise ValueError(
            f"{key(param)}={min_size} leaves no class: the largest class has {sizes.max()} "
            f"images; lower {key(param)}"
        )
    from scipy.spatial import cKDTree  # here, not at import: listing plugins stays light

    if mode == "merge":
        centroids = np.zeros((len(sizes), points.shape[1]))
        np.add.at(centroids, labels, points)
        centroids /= sizes[:, None]
        kept_ids = np.flatnonzero(kept)
        _, nearest = cKDTree(centroids[kept_ids]).query(centroids[~kept], k=1)
        mapping = np.arange(len(sizes))
        mapping[~kept] = kept_ids[np.asarray(nearest, dtype=np.int64)]
        new = mapping[labels]
    else:
        small_img = ~kept[labels]
        kept_img = np.flatnonzero(~small_img)
        _, nearest = cKDTree(points[kept_img]).query(points[small_img], k=1)
        new = labels.copy()
        new[small_img] = labels[kept_img[np.asarray(nearest, dtype=np.int64)]]
    return relabel_first_appearance(new)
