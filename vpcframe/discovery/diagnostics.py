"""How place-like a partition is, and what a round's descriptors cluster on (issue #26).

Two questions of iterative discovery (docs/discovery.md, "The study"):

* **Are the classes places?** :func:`place_purity` scores a partition against the ground-truth
  rule of docs/METHOD.md (section 3): a training image is *pure* when it would be "the same
  place" as its class's representative image (the class medoid of
  :mod:`vpcframe.metrics.medoids`): within ``gt.max_distance_m`` metres of it and within
  ``gt.max_heading_deg`` degrees of its heading. The share of pure images is 1 when every
  class is one place as the scoring sees it, whatever the strategy.
* **Do the descriptors encode places?** :func:`feature_cluster_purity` clusters the
  descriptors a round partitions with by plain k-means (no location constraint) into as many
  clusters as the round has classes and scores those clusters with :func:`place_purity`: a
  rising value over rounds means the fine-tuned features separate places better than the
  pretrained ones; a falling one, that they learnt something else.

Both are deterministic (k-means seeded) and cost little next to a fine-tuning (medoids are
exact; k-means runs one initialisation, mini-batch above :data:`MINIBATCH_ABOVE` images).
"""

from __future__ import annotations

import numpy as np

from vpcframe.config.schema import GroundTruthConfig
from vpcframe.geometry import heading_difference_deg
from vpcframe.tracking import names
from vpcframe.types import Poses

#: Above this many images k-means is mini-batch (as the appearance strategies' ``auto``): at
#: NCLT scale (25k images, hundreds of classes) exact k-means would take minutes.
MINIBATCH_ABOVE = 10_000


def place_purity(poses: Poses, labels: np.ndarray, max_distance_m: float,
                 max_heading_deg: float) -> dict[str, float]:
    """Place purity of ``labels`` over the images of ``poses``.

    Args:
        poses: the ``N`` training poses (``xy`` metres, ``yaw`` radians).
        labels: ``(N,)`` non-negative integer class of each image.
        max_distance_m, max_heading_deg: the ground-truth rule's bounds (``gt.*``).

    Returns:
        ``place_purity``: share in [0, 1] of images within both bounds of their class's medoid
        image; ``medoid_dist_median_m``: median distance in metres from an image to its class's
        medoid; ``medoid_heading_median_deg``: median heading difference in degrees [0, 180].
        NaN for an empty partition.
    """
    from vpcframe.metrics.medoids import class_medoids

    labels = np.asarray(labels).reshape(-1)
    if len(labels) != len(poses):
        raise ValueError(f"labels must have one entry per pose ({len(poses)}), got {len(labels)}")
    if len(labels) == 0:
        return {"place_purity": float("nan"), "medoid_dist_median_m": float("nan"),
                "medoid_heading_median_deg": float("nan")}
    labels = labels.astype(np.int64)
    medoids = class_medoids(poses.xy, labels, progress=False)
    representative = medoids.index[labels]
    dist = np.linalg.norm(poses.xy - poses.xy[representative], axis=1)
    heading = heading_difference_deg(poses.yaw, poses.yaw[representative])
    pure = (dist <= max_distance_m) & (heading <= max_heading_deg)
    return {"place_purity": float(pure.mean()),
            "medoid_dist_median_m": float(np.median(dist)),
            "medoid_heading_median_deg": float(np.median(heading))}


def feature_cluster_purity(features: np.ndarray, poses: Poses, n_clusters: int,
                           max_distance_m: float, max_heading_deg: float,
                           seed: int = 0) -> float:
    """:func:`place_purity` of plain k-means of ``features`` into ``n_clusters`` clusters.

    Args:
        features: ``(N, D)`` descriptors of the ``N`` images of ``poses`` (L2-normalised
            first, as the appearance strategies do).
        n_clusters: clusters, in ``[1, N]`` (the round's class count).
        seed: k-means' random state.
    """
    from vpcframe.strategies.kmeans import choose_algorithm, kmeans_labels

    features = np.asarray(features, dtype=np.float32)
    if features.ndim != 2 or len(features) != len(poses):
        raise ValueError(f"features must be (N, D) with N = {len(poses)} poses, got "
                         f"{features.shape}")
    if not 1 <= n_clusters <= len(features):
        raise ValueError(f"n_clusters must be in [1, {len(features)}], got {n_clusters}")
    norms = np.linalg.norm(features, axis=1, keepdims=True)
    unit = features / np.maximum(norms, 1e-12)
    algorithm = choose_algorithm("auto", len(unit), MINIBATCH_ABOVE)
    labels = kmeans_labels(unit, n_clusters, seed, algorithm=algorithm, n_init=1)
    return place_purity(poses, labels, max_distance_m, max_heading_deg)["place_purity"]


def round_diagnostics(poses: Poses, labels: np.ndarray, gt: GroundTruthConfig,
                      features: np.ndarray | None = None, seed: int = 0) -> dict[str, float]:
    """The values a round logs beside its partition: ``partition/place_purity``,
    ``partition/medoid_dist_median_m``, ``partition/medoid_heading_median_deg`` and, when
    ``features`` (the ``(N, D)`` descriptors the round partitioned with) are given,
    ``discovery/feature_place_purity`` (k-means into as many clusters as ``labels`` has
    classes)."""
    values = {f"{names.PARTITION_PREFIX}{key}": value for key, value in
              place_purity(poses, labels, gt.max_distance_m, gt.max_heading_deg).items()}
    if features is not None and len(labels):
        n_classes = int(len(np.unique(labels)))
        values[f"{names.DISCOVERY_PREFIX}feature_place_purity"] = feature_cluster_purity(
            features, poses, n_classes, gt.max_distance_m, gt.max_heading_deg, seed)
    return values


__all__ = ["feature_cluster_purity", "place_purity", "round_diagnostics"]
