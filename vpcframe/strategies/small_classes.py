"""What happens to classes with too few images in the cell strategies (``merge`` or ``drop``).

The strategy contract labels every training image exactly once, so neither mode leaves an image
out; they differ in granularity:

* ``merge``: a small class is absorbed *as a whole* into the kept class whose centroid is
  nearest to its centroid;
* ``drop``: the small class is dissolved and *each of its images* takes the class of the nearest
  kept image, as a test image takes the class of its nearest training image in the ground truth.

In both modes the candidates are restricted to the heading bin nearest to the small class's own
(its own bin when it has a kept class, else the nearest bins around the compass), so a place
seen in one direction is not merged into the opposite direction while a same-direction class
exists. Distances are Euclidean in (x, y) metres.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from vpcframe.strategies.base import key
from vpcframe.strategies.headings import bin_distance
from vpcframe.strategies.labels import relabel_first_appearance

#: Values of the ``small_classes`` option.
SMALL_CLASS_MODES = ("merge", "drop")


def absorb_small_classes(
    labels: np.ndarray,
    xy: np.ndarray,
    bins: np.ndarray,
    n_bins: int,
    min_size: int,
    mode: str,
    param: str,
) -> np.ndarray:
    """Relabel the images of classes with fewer than ``min_size`` images.

    Args:
        labels: ``(N,)`` int64 contiguous labels; every class lies in one heading bin.
        xy: ``(N, 2)`` float64 positions in metres.
        bins: ``(N,)`` int64 heading bin of each image, ``0..n_bins-1``.
        n_bins: number of heading bins (1 when headings are ignored).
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
    first_image = np.full(len(sizes), len(labels))
    np.minimum.at(first_image, labels, np.arange(len(labels)))
    class_bin = bins[first_image]
    new = labels.copy()
    if mode == "merge":
        centroids = np.zeros((len(sizes), 2))
        np.add.at(centroids, labels, xy)
        centroids /= sizes[:, None]
        kept_ids = np.flatnonzero(kept)
        target = _nearest_in_nearest_bin(
            centroids[~kept], class_bin[~kept], centroids[kept_ids], class_bin[kept_ids], n_bins
        )
        mapping = np.arange(len(sizes))
        mapping[np.flatnonzero(~kept)] = kept_ids[target]
        new = mapping[labels]
    else:
        small_img = ~kept[labels]
        kept_img = np.flatnonzero(~small_img)
        target = _nearest_in_nearest_bin(
            xy[small_img], bins[small_img], xy[kept_img], bins[kept_img], n_bins
        )
        new[small_img] = labels[kept_img[target]]
    return relabel_first_appearance(new)


def _nearest_in_nearest_bin(
    query_xy: np.ndarray,
    query_bin: np.ndarray,
    ref_xy: np.ndarray,
    ref_bin: np.ndarray,
    n_bins: int,
) -> np.ndarray:
    """Index into the references of each query's nearest reference among the nearest bins."""
    result = np.empty(len(query_xy), dtype=np.int64)
    ref_bins_present = np.unique(ref_bin)
    for b in np.unique(query_bin):
        queries = np.flatnonzero(query_bin == b)
        dist = bin_distance(b, ref_bins_present, n_bins)
        near_bins = ref_bins_present[dist == dist.min()]
        candidates = np.flatnonzero(np.isin(ref_bin, near_bins))
        _, nearest = cKDTree(ref_xy[candidates]).query(query_xy[queries], k=1)
        result[queries] = candidates[np.asarray(nearest, dtype=np.int64)]
    return result
