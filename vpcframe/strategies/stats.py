"""Summary statistics of a partition (the pipeline logs them as ``partition/<key>``)."""

from __future__ import annotations

import numpy as np


def class_sizes(labels: np.ndarray) -> np.ndarray:
    """``(C,)`` int64 number of images of each class of contiguous ``(N,)`` labels ``0..C-1``."""
    labels = np.asarray(labels).reshape(-1)
    if len(labels) == 0:
        return np.zeros(0, dtype=np.int64)
    if not np.issubdtype(labels.dtype, np.integer) or labels.min() < 0:
        raise ValueError("labels must be non-negative integers")
    return np.bincount(labels.astype(np.int64)).astype(np.int64)


def partition_stats(labels: np.ndarray) -> dict[str, float]:
    """Number of classes and class-size min / median / max of ``(N,)`` integer labels.

    Only labels that occur count as classes (for contiguous labels that is ``max + 1``).
    Returns floats keyed ``n_classes``, ``size_min``, ``size_median``, ``size_max``; all 0 for
    an empty array.
    """
    sizes = class_sizes(labels)
    sizes = sizes[sizes > 0]
    if len(sizes) == 0:
        return {"n_classes": 0.0, "size_min": 0.0, "size_median": 0.0, "size_max": 0.0}
    return {
        "n_classes": float(len(sizes)),
        "size_min": float(sizes.min()),
        "size_median": float(np.median(sizes)),
        "size_max": float(sizes.max()),
    }
