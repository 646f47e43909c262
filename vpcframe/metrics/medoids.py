"""Exact medoids of each class's training positions, in bounded memory.

The medoid of a class is the position of one of its training images: the one whose sum of
Euclidean distances to the class's other images is smallest (ties: the lowest training index).
Small classes (up to 32 images) are processed together, padded to a ``(B, n, n)`` distance
array of at most ``block_elements`` entries; every bigger class alone with
``scipy.spatial.distance.cdist``, ``block_elements // n`` rows at a time. Either way the result
is exact and memory stays around ``3 × max(block_elements, 32²) × 8`` bytes, whatever the
class sizes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from tqdm.auto import tqdm

#: Distances computed at once; 2**22 float64 values is 32 MiB per temporary array.
DEFAULT_BLOCK_ELEMENTS = 1 << 22
#: Classes up to this size are done together, padded into one ``(B, n, n)`` array (a Python
#: loop over thousands of tiny classes would dominate); bigger ones one by one with ``cdist``.
_BATCH_MAX_SIZE = 32
#: Show a progress bar when the total number of pairwise distances exceeds this.
_PROGRESS_MIN_PAIRS = 1 << 28


@dataclass(frozen=True)
class ClassMedoids:
    """The medoid of every class.

    Attributes:
        index: ``(C,)`` int64 training-image index of each class's medoid, ``-1`` for an empty
            class.
        xy: ``(C, 2)`` float64 metres, the medoid positions, NaN for an empty class.
    """

    index: np.ndarray
    xy: np.ndarray


def class_medoids(
    xy: np.ndarray,
    labels: np.ndarray,
    n_classes: int | None = None,
    block_elements: int = DEFAULT_BLOCK_ELEMENTS,
    progress: bool = True,
) -> ClassMedoids:
    """Medoid of the positions of each class.

    Args:
        xy: ``(N, 2)`` float64 metres, one position per training image.
        labels: ``(N,)`` int class of each training image, in ``[0, n_classes)``.
        n_classes: C; defaults to ``labels.max() + 1``.
        block_elements: bound on the pairwise distances held in memory at once (>= 1).
        progress: show a tqdm bar when the work is large (over 2**28 distances).

    Returns:
        :class:`ClassMedoids` with ``C`` entries.
    """
    xy = np.asarray(xy, dtype=np.float64)
    labels = np.asarray(labels, dtype=np.int64)
    if xy.ndim != 2 or xy.shape[1] != 2 or labels.shape != (len(xy),):
        raise ValueError(f"xy must be (N, 2) and labels (N,), got {xy.shape} and {labels.shape}")
    if block_elements < 1:
        raise ValueError(f"block_elements must be >= 1, got {block_elements}")
    c = int(labels.max()) + 1 if n_classes is None and len(labels) else int(n_classes or 0)
    sizes = np.bincount(labels, minlength=c)
    if len(sizes) != c:
        raise ValueError(f"labels must lie in [0, {c}), got max {labels.max()}")
    order = np.argsort(labels, kind="stable")  # members of each class in training order
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)

    index = np.full(c, -1, dtype=np.int64)
    by_size = np.argsort(sizes, kind="stable")
    small = by_size[(sizes[by_size] > 0) & (sizes[by_size] <= _BATCH_MAX_SIZE)]
    large = by_size[sizes[by_size] > _BATCH_MAX_SIZE]
    per_batch = max(1, block_elements // _BATCH_MAX_SIZE**2)
    total_pairs = float(np.sum(sizes.astype(np.float64) ** 2))
    bar = tqdm(
        total=len(small) + len(large), desc="class medoids", unit="class",
        disable=not progress or total_pairs < _PROGRESS_MIN_PAIRS,
    )
    for start in range(0, len(small), per_batch):
        batch = small[start : start + per_batch]
        index[batch] = _medoids_batched(xy, order, starts[batch], sizes[batch])
        bar.update(len(batch))
    for label in large:
        members = order[starts[label] : starts[label] + sizes[label]]
        index[label] = members[_medoid_blocked(xy[members], block_elements)]
        bar.update(1)
    bar.close()

    medoid_xy = np.full((c, 2), np.nan)
    present = index >= 0
    medoid_xy[present] = xy[index[present]]
    return ClassMedoids(index=index, xy=medoid_xy)


def _medoids_batched(
    xy: np.ndarray, order: np.ndarray, starts: np.ndarray, sizes: np.ndarray
) -> np.ndarray:
    """Medoid training index of each of B classes, in one padded ``(B, n, n)`` block."""
    width = int(sizes.max())
    offsets = np.arange(width)
    mask = offsets[None, :] < sizes[:, None]  # (B, n) real members
    members = order[np.where(mask, starts[:, None] + offsets[None, :], starts[:, None])]
    pts = xy[members]  # (B, n, 2); padded slots repeat the first member
    dist = np.hypot(
        pts[:, :, None, 0] - pts[:, None, :, 0], pts[:, :, None, 1] - pts[:, None, :, 1]
    )
    dist *= mask[:, None, :]
    sums = dist.sum(axis=2)
    sums[~mask] = np.inf
    best = np.argmin(sums, axis=1)  # first minimum: lowest training index among ties
    return members[np.arange(len(members)), best]


def _medoid_blocked(pts: np.ndarray, block_elements: int) -> int:
    """Position (in ``pts``) of the medoid of one class, ``block_elements // n`` rows at a time."""
    from scipy.spatial.distance import cdist  # here: importing the metrics stays light

    n = len(pts)
    step = max(1, block_elements // n)
    sums = np.empty(n)
    for start in range(0, n, step):
        sums[start : start + step] = cdist(pts[start : start + step], pts).sum(axis=1)
    return int(np.argmin(sums))
