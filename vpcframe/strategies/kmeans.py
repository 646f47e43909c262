"""Seeded k-means of appearance features (scikit-learn), exact or mini-batch by size."""

from __future__ import annotations

import warnings

import numpy as np

#: Values of the ``kmeans`` option.
KMEANS_ALGORITHMS = ("auto", "full", "minibatch")


def choose_algorithm(algorithm: str, n_images: int, minibatch_above: int) -> str:
    """``"full"`` or ``"minibatch"``: ``"auto"`` picks mini-batch when ``n_images > minibatch_above``."""
    if algorithm == "auto":
        return "minibatch" if n_images > minibatch_above else "full"
    if algorithm not in KMEANS_ALGORITHMS:
        raise ValueError(f"unknown k-means algorithm {algorithm!r}; expected {KMEANS_ALGORITHMS}")
    return algorithm


def kmeans_labels(
    x: np.ndarray,
    n_clusters: int,
    seed: int,
    algorithm: str = "full",
    n_init: int = 3,
    max_iter: int = 100,
    batch_size: int = 2048,
    may_modify: bool = False,
) -> np.ndarray:
    """Cluster index (``0..n_clusters-1``) of each row of ``(N, d)`` float32 ``x``.

    ``"full"`` is :class:`sklearn.cluster.KMeans` (Lloyd, k-means++ init, ``n_init`` restarts);
    ``"minibatch"`` is :class:`sklearn.cluster.MiniBatchKMeans`. Both are seeded with ``seed``.
    ``may_modify`` lets exact k-means centre ``x`` in place instead of copying it (the values are
    restored afterwards up to rounding). With fewer distinct rows than ``n_clusters`` some
    clusters stay empty; callers renumber labels anyway.

    Returns:
        ``(N,)`` int64 cluster indices.
    """
    from sklearn.cluster import KMeans, MiniBatchKMeans
    from sklearn.exceptions import ConvergenceWarning

    if n_clusters == 1:
        return np.zeros(len(x), dtype=np.int64)
    with warnings.catch_warnings():
        # duplicated rows (a robot standing still) make "fewer distinct clusters" warnings
        warnings.simplefilter("ignore", ConvergenceWarning)
        common = {"n_clusters": n_clusters, "n_init": n_init, "max_iter": max_iter,
                  "random_state": seed}
        if algorithm == "full":
            model = KMeans(**common, copy_x=not may_modify)
        elif algorithm == "minibatch":
            model = MiniBatchKMeans(**common, batch_size=batch_size)
        else:
            raise ValueError(f"algorithm must be 'full' or 'minibatch', got {algorithm!r}")
        labels = model.fit_predict(x)
    return np.asarray(labels, dtype=np.int64)
