"""Turning grouping keys into contract-abiding labels.

The contract itself is checked by :func:`vpcframe.plugins.contracts.check_labels`, the one
check every strategy (built-in or third-party) goes through.

Labels of every built-in strategy are numbered in order of first appearance in the session's
time order: the earliest image has label 0, the next image that starts a new class gets 1, and
so on. That makes the numbering independent of how a clustering library happened to name its
clusters, and a plot coloured by label shows neighbouring places in different colours.
"""

from __future__ import annotations

import numpy as np


def group_labels(*keys: np.ndarray) -> np.ndarray:
    """Labels of the groups of images sharing every key, numbered by first appearance.

    Args:
        keys: one or more ``(N,)`` integer arrays (e.g. appearance cluster and interval index);
            two images share a label iff they agree on every key.

    Returns:
        ``(N,)`` int64 labels contiguous ``0..C-1``.
    """
    if not keys:
        raise ValueError("group_labels needs at least one key array")
    n = len(keys[0])
    if any(len(k) != n for k in keys):
        raise ValueError("all key arrays must have the same length")
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    stacked = np.stack([np.asarray(k, dtype=np.int64) for k in keys], axis=1)
    _, inverse = np.unique(stacked, axis=0, return_inverse=True)
    return relabel_first_appearance(inverse.reshape(-1))


def relabel_first_appearance(labels: np.ndarray) -> np.ndarray:
    """Renumber arbitrary non-negative integer labels to ``0..C-1`` in order of first appearance.

    ``(N,)`` integers in, ``(N,)`` int64 out; images that shared a label still do, and no others.
    """
    labels = np.asarray(labels, dtype=np.int64).reshape(-1)
    if len(labels) == 0:
        return labels.copy()
    values, first, inverse = np.unique(labels, return_index=True, return_inverse=True)
    rank = np.empty(len(values), dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(len(values), dtype=np.int64)
    return rank[inverse.reshape(-1)]
