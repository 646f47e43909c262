"""The paper's ``time_appearance`` and ``location_appearance`` strategies.

1. Each image is represented by its appearance descriptor (optionally PCA-reduced and/or L2
   normalised) and k-means clusters the descriptors into ``n_appearance`` clusters.
2. The session is cut into K equal intervals of the cue (time, resp. travel distance), exactly
   as ``time`` / ``location`` do.
3. A class is a non-empty intersection of one appearance cluster with one interval.
4. Intersections with fewer than ``min_class_size`` images are merged into the adjacent class of
   the same appearance cluster nearest along the cue (see :mod:`vpcframe.strategies.merge`).

The number of classes is therefore data-dependent (at most ``n_appearance * K``); it is logged
and the pipeline reports it as ``partition/n_classes``. Labels are numbered in time order.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import ClassVar, Optional

import numpy as np

from vpcframe.strategies.base import CountConfig, PartitionStrategy, key
from vpcframe.strategies.cues import cue_values, equal_intervals
from vpcframe.strategies.embedding import embed
from vpcframe.strategies.kmeans import KMEANS_ALGORITHMS, choose_algorithm, kmeans_labels
from vpcframe.strategies.labels import relabel_first_appearance
from vpcframe.strategies.merge import merge_small_neighbours
from vpcframe.strategies.stage_bar import stages
from vpcframe.strategies.threads import single_blas_thread
from vpcframe.types import Poses
from vpcframe.validation import check_bool, check_choice, check_int, check_optional_int

log = logging.getLogger(__name__)


@dataclass
class AppearanceIntervalConfig(CountConfig):
    """Config of ``time_appearance`` and ``location_appearance``.

    Attributes:
        K: number of equal cue intervals each appearance cluster is split by (integer >= 1, at
            most the number of images).
        n_appearance: number of k-means appearance clusters (integer >= 1, at most the number
            of images).
        min_class_size: intersections with fewer images are merged into a neighbour of the same
            appearance cluster (integer >= 1; 1 disables merging). An appearance cluster smaller
            than this stays one (small) class.
        pca_dim: principal components kept before k-means, or null for the raw descriptors
            (integer >= 1; capped at min(N, D)).
        normalize: L2-normalise descriptors (after PCA) before k-means.
        kmeans: ``auto`` (exact KMeans up to ``minibatch_above`` images, MiniBatchKMeans above),
            ``full`` or ``minibatch``.
        minibatch_above: the image count above which ``auto`` uses MiniBatchKMeans (>= 1).
        n_init: k-means restarts, best inertia kept (>= 1).
        max_iter: k-means iterations per restart (>= 1).
    """

    n_appearance: int = 8
    min_class_size: int = 3
    pca_dim: Optional[int] = None
    normalize: bool = False
    kmeans: str = "auto"
    minibatch_above: int = 10000
    n_init: int = 3
    max_iter: int = 100
    at_most_images: ClassVar[tuple[str, ...]] = ("K", "n_appearance")

    def __post_init__(self) -> None:
        super().__post_init__()
        check_int(key("n_appearance"), self.n_appearance, 1)
        check_int(key("min_class_size"), self.min_class_size, 1)
        check_optional_int(key("pca_dim"), self.pca_dim, 1)
        check_bool(key("normalize"), self.normalize)
        check_choice(key("kmeans"), self.kmeans, KMEANS_ALGORITHMS)
        check_int(key("minibatch_above"), self.minibatch_above, 1)
        check_int(key("n_init"), self.n_init, 1)
        check_int(key("max_iter"), self.max_iter, 1)


def split_clusters_by_intervals(
    clusters: np.ndarray, intervals: np.ndarray, cue: np.ndarray, min_class_size: int
) -> np.ndarray:
    """Classes = non-empty (cluster, interval) intersections, small ones merged.

    Args:
        clusters: ``(N,)`` int appearance cluster of each image.
        intervals: ``(N,)`` int cue interval of each image.
        cue: ``(N,)`` float non-decreasing cue (time or travel distance), images in time order.
        min_class_size: see :class:`AppearanceIntervalConfig`.

    Returns:
        ``(N,)`` int64 labels contiguous ``0..C-1`` in order of first appearance.
    """
    clusters = np.asarray(clusters, dtype=np.int64)
    intervals = np.asarray(intervals, dtype=np.int64)
    n_intervals = int(intervals.max()) + 1
    # sorted by (cluster, interval): each cluster's intersections are contiguous and cue-ordered
    groups, group_of = np.unique(clusters * n_intervals + intervals, return_inverse=True)
    group_of = group_of.reshape(-1)
    sizes = np.bincount(group_of, minlength=len(groups))
    lo = np.full(len(groups), np.inf)
    hi = np.full(len(groups), -np.inf)
    np.minimum.at(lo, group_of, cue)
    np.maximum.at(hi, group_of, cue)
    owner = np.arange(len(groups), dtype=np.int64)
    if min_class_size > 1:
        group_cluster = groups // n_intervals
        starts = np.flatnonzero(np.r_[True, group_cluster[1:] != group_cluster[:-1]])
        ends = np.r_[starts[1:], len(groups)]
        for s, e in zip(starts, ends):
            owner[s:e] = s + merge_small_neighbours(lo[s:e], hi[s:e], sizes[s:e], min_class_size)
    return relabel_first_appearance(owner[group_of])


class _AppearanceIntervalStrategy(PartitionStrategy):
    """k-means appearance clusters split by K equal intervals of :attr:`cue`."""

    config_class: ClassVar[type[AppearanceIntervalConfig]] = AppearanceIntervalConfig
    needs_features: ClassVar[bool] = True
    cue: ClassVar[str] = ""

    def _labels(self, poses: Poses, features: np.ndarray | None, seed: int) -> np.ndarray:
        cfg: AppearanceIntervalConfig = self.config
        assert features is not None
        n = len(poses)
        with stages(f"{cfg.name or self.cue} partition", ["embed", "k-means", "split"]) as advance, \
                single_blas_thread():
            x = embed(features, cfg.pca_dim, cfg.normalize, seed)
            advance()
            algorithm = choose_algorithm(cfg.kmeans, n, cfg.minibatch_above)
            clusters = kmeans_labels(
                x.values,
                cfg.n_appearance,
                seed,
                algorithm=algorithm,
                n_init=cfg.n_init,
                max_iter=cfg.max_iter,
                may_modify=x.owned,
            )
            advance()
            cue = cue_values(poses, self.cue)
            intervals = equal_intervals(cue, cfg.K)
            cue_f = (cue - cue[0]).astype(np.float64)
            labels = split_clusters_by_intervals(clusters, intervals, cue_f, cfg.min_class_size)
            advance()
        log.info(
            "%s: %d classes from %d appearance clusters x %d intervals (k-means: %s)",
            type(self).__name__, labels.max() + 1, cfg.n_appearance, cfg.K, algorithm,
        )
        return labels


class TimeAppearanceStrategy(_AppearanceIntervalStrategy):
    """``time_appearance``: appearance clusters split by K equal-duration intervals."""

    cue = "time"


class LocationAppearanceStrategy(_AppearanceIntervalStrategy):
    """``location_appearance``: appearance clusters split by K equal-distance intervals."""

    cue = "location"
