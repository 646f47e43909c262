"""``appearance_graph`` (ours): classes contiguous in pose space and coherent in appearance.

Agglomerative clustering (scikit-learn, ``ward`` or ``average`` linkage) of the appearance
descriptors (optionally PCA-reduced, L2-normalised), constrained by a connectivity graph so that
only images near each other in pose space can be merged:

* the k nearest neighbours of each image in the pose embedding
  ``(x, y, s·cos yaw, s·sin yaw)``, with ``s = heading_scale_m`` metres (opposite headings are
  ``2s`` apart, so ``s = 0`` ignores heading) — this is what lets revisits of a place merge;
* the trajectory chain (each image with the next one), which keeps the graph connected.

The tree is cut at exactly ``K`` clusters. Cost grows quickly with N (the linkage is at least
quadratic in the number of items merged), so above ``max_segments`` images the trajectory is
first cut into ``max(max_segments, K)`` runs of consecutive images of (almost) equal count; each
run is represented by its mean descriptor and mean pose, the runs are agglomerated instead of
the images, and every image takes its run's class. At NCLT scale (25k images, 3000 runs of ~8
images, i.e. under 2 s of driving at 5 Hz) a run is far smaller than a place.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar, Optional

import numpy as np

from vpcframe.strategies.base import CountConfig, PartitionStrategy, key
from vpcframe.strategies.embedding import embed
from vpcframe.strategies.labels import relabel_first_appearance
from vpcframe.strategies.stage_bar import stages
from vpcframe.strategies.threads import single_blas_thread
from vpcframe.types import Poses
from vpcframe.validation import check_bool, check_choice, check_int, check_optional_int, check_real

if TYPE_CHECKING:
    from scipy import sparse

log = logging.getLogger(__name__)

#: Values of the ``linkage`` option.
LINKAGES = ("ward", "average")


@dataclass
class AppearanceGraphConfig(CountConfig):
    """Config of ``appearance_graph``.

    Attributes:
        K: the number of classes (integer >= 1, at most the number of images); exact.
        n_neighbors: pose-space neighbours per image in the connectivity graph (integer >= 1).
        heading_scale_m: metres that one unit of heading vector counts for in the pose
            embedding (>= 0; 0 ignores heading).
        linkage: ``ward`` or ``average``.
        pca_dim: principal components kept, or null for the raw descriptors (integer >= 1).
        normalize: L2-normalise descriptors (after PCA).
        max_segments: above this many images, runs of consecutive images are agglomerated
            instead of images (integer >= 2).
    """

    n_neighbors: int = 10
    heading_scale_m: float = 10.0
    linkage: str = "ward"
    pca_dim: Optional[int] = 64
    normalize: bool = True
    max_segments: int = 3000

    def __post_init__(self) -> None:
        super().__post_init__()
        check_int(key("n_neighbors"), self.n_neighbors, 1)
        check_real(key("heading_scale_m"), self.heading_scale_m, 0.0)
        check_choice(key("linkage"), self.linkage, LINKAGES)
        check_optional_int(key("pca_dim"), self.pca_dim, 1)
        check_bool(key("normalize"), self.normalize)
        check_int(key("max_segments"), self.max_segments, 2)


def pose_embedding(poses: Poses, heading_scale_m: float) -> np.ndarray:
    """``(N, 4)`` float64 ``(x, y, s·cos yaw, s·sin yaw)`` in metres."""
    yaw = np.asarray(poses.yaw, dtype=np.float64)
    return np.column_stack(
        [poses.xy, heading_scale_m * np.cos(yaw), heading_scale_m * np.sin(yaw)]
    )


def connectivity_graph(points: np.ndarray, n_neighbors: int) -> sparse.csr_matrix:
    """Symmetric ``(N, N)`` 0/1 sparse graph: k nearest neighbours plus the chain i — i+1.

    ``points`` are ``(N, d)`` in time order; the chain makes the graph connected.
    """
    from scipy import sparse
    from sklearn.neighbors import kneighbors_graph

    n = len(points)
    chain = sparse.eye(n, n, k=1, format="csr")
    graph = chain
    k = min(n_neighbors, n - 1)
    if k >= 1:
        graph = graph + kneighbors_graph(points, n_neighbors=k, include_self=False)
    graph = graph + graph.T
    graph.data[:] = 1.0
    return graph.tocsr()


def trajectory_segments(n_images: int, n_segments: int) -> np.ndarray:
    """``(N,)`` int64 run index of each image: ``n_segments`` consecutive runs of near-equal size."""
    return (np.arange(n_images, dtype=np.int64) * n_segments) // n_images


def agglomerate(
    values: np.ndarray, points: np.ndarray, n_clusters: int, n_neighbors: int, linkage: str
) -> np.ndarray:
    """``(S,)`` int64 cluster of each item: ``values`` ``(S, d)`` clustered under the pose graph."""
    from sklearn.cluster import AgglomerativeClustering

    s = len(values)
    if n_clusters >= s:
        return np.arange(s, dtype=np.int64)
    if n_clusters == 1:
        return np.zeros(s, dtype=np.int64)
    model = AgglomerativeClustering(
        n_clusters=n_clusters,
        connectivity=connectivity_graph(points, n_neighbors),
        linkage=linkage,
    )
    return np.asarray(model.fit_predict(values), dtype=np.int64)


class AppearanceGraphStrategy(PartitionStrategy):
    """Exactly K classes: appearance agglomeration constrained to pose-space neighbours."""

    config_class: ClassVar[type[AppearanceGraphConfig]] = AppearanceGraphConfig
    needs_features: ClassVar[bool] = True

    def _labels(self, poses: Poses, features: np.ndarray | None, seed: int) -> np.ndarray:
        cfg: AppearanceGraphConfig = self.config
        assert features is not None
        n = len(poses)
        with stages(cfg.name or "appearance_graph", ["embed", "segments", "agglomerate"]) as advance, \
                single_blas_thread():
            x = embed(features, cfg.pca_dim, cfg.normalize, seed).values
            advance()
            points = pose_embedding(poses, cfg.heading_scale_m)
            if n > cfg.max_segments:
                n_segments = max(cfg.max_segments, cfg.K)
                segment = trajectory_segments(n, n_segments)
                starts = np.flatnonzero(np.r_[True, segment[1:] != segment[:-1]])
                counts = np.diff(np.r_[starts, n])[:, None]
                x = np.add.reduceat(x, starts, axis=0) / counts.astype(np.float32)  # float32
                if cfg.normalize:
                    norms = np.linalg.norm(x, axis=1, keepdims=True)
                    np.divide(x, norms, out=x, where=norms > 0)
                points = np.add.reduceat(points, starts, axis=0) / counts
            else:
                segment = np.arange(n, dtype=np.int64)
            advance()
            clusters = agglomerate(x, points, cfg.K, cfg.n_neighbors, cfg.linkage)
            advance()
        labels = relabel_first_appearance(clusters[segment])
        log.info("appearance_graph: %d classes from %d items", labels.max() + 1, len(x))
        return labels
