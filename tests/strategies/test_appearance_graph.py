"""``appearance_graph``: exactly K classes, connected in pose space, cut where appearance changes,
revisits merged, pre-segmentation of long sessions."""

from __future__ import annotations

import numpy as np
from scipy.sparse.csgraph import connected_components
from strategy_helpers import EAST, join, poses, street_pass

from vpcframe.strategies.appearance_graph import (
    AppearanceGraphConfig,
    AppearanceGraphStrategy,
    connectivity_graph,
    pose_embedding,
    trajectory_segments,
)


def graph_labels(p, f, **kwargs):
    return AppearanceGraphStrategy(AppearanceGraphConfig(**kwargs)).partition(p, f, 0)


def street_features(y: np.ndarray, rng: np.random.Generator, noise: float = 0.05) -> np.ndarray:
    """Appearance that changes smoothly along a street and jumps at y = 30 and y = 70."""
    zone = np.searchsorted([30.0, 70.0], y, side="right")
    base = np.eye(8, dtype=np.float32)[zone] * 3.0
    return base + noise * rng.normal(size=(len(y), 8)).astype(np.float32)


def test_cuts_fall_where_the_appearance_changes():
    rng = np.random.default_rng(0)
    p = join(street_pass(0, 99, x=0.0))
    labels = graph_labels(p, street_features(p.xy[:, 1], rng), K=3, pca_dim=None)
    y = p.xy[:, 1]
    assert labels.tolist() == [0] * int(np.sum(y < 30)) + [1] * 40 + [2] * 30


def test_exactly_k_classes_each_connected_in_pose_space():
    rng = np.random.default_rng(1)
    n = 300
    yaw = np.cumsum(rng.normal(0, 0.3, n))
    xy = np.cumsum(np.column_stack([np.cos(yaw), np.sin(yaw)]) * 2.0, axis=0)
    p = poses(xy, yaw)
    f = rng.normal(size=(n, 16)).astype(np.float32)
    for linkage in ("ward", "average"):
        cfg = dict(K=17, n_neighbors=5, heading_scale_m=10.0, linkage=linkage, pca_dim=8)
        labels = graph_labels(p, f, **cfg)
        assert labels.max() + 1 == 17
        graph = connectivity_graph(pose_embedding(p, 10.0), 5)
        for c in range(17):
            members = np.flatnonzero(labels == c)
            n_parts, _ = connected_components(graph[members][:, members], directed=False)
            assert n_parts == 1, (linkage, c)


def test_revisits_of_a_place_merge():
    # the same street driven twice in the same direction, with a different-looking detour between
    rng = np.random.default_rng(2)
    street = street_pass(0, 99, x=0.0)
    detour = (np.column_stack([np.linspace(0, 300, 60), np.full(60, 200.0)]), np.zeros(60))
    p = join(street, detour, street_pass(0.5, 99.5, x=1.0))
    y = p.xy[:, 1]
    f = street_features(y, rng)
    f[100:160] = np.eye(8, dtype=np.float32)[5] * 3.0 + 0.05 * rng.normal(size=(60, 8))
    labels = graph_labels(p, f, K=4, pca_dim=None, n_neighbors=8)
    first, second = labels[:100], labels[160:]
    assert np.mean(first == second) > 0.95  # the second pass lands in the first pass's classes
    assert len(set(labels[100:160]) & set(first)) == 0


def test_long_sessions_are_agglomerated_as_runs_of_consecutive_images():
    rng = np.random.default_rng(3)
    p = join(street_pass(0, 299, x=0.0))
    f = street_features(p.xy[:, 1] / 3, rng)
    labels = graph_labels(p, f, K=3, max_segments=50, pca_dim=None)
    segment = trajectory_segments(300, 50)
    assert np.bincount(segment).tolist() == [6] * 50
    for s in range(50):
        assert len(set(labels[segment == s])) == 1
    assert labels.max() + 1 == 3
    # the runs are 6 images long, so the cuts (at images 90 and 210) stay where they were
    assert labels.tolist() == [0] * 90 + [1] * 120 + [2] * 90


def test_heading_weight_decides_whether_opposite_directions_can_share_a_class():
    # one street out and back; appearance depends only on the place (zones y < 30, < 70, >= 70)
    rng = np.random.default_rng(4)
    p = join(street_pass(0, 99, x=0.0), street_pass(99, 0, x=0.0))
    f = street_features(p.xy[:, 1], rng)

    def mixed_classes(scale):
        labels = graph_labels(p, f, K=3, heading_scale_m=scale, n_neighbors=5, pca_dim=None)
        return len(set(labels[:100]) & set(labels[100:]))

    assert mixed_classes(0.0) == 3  # heading ignored: each zone is one class, both directions
    # heading weighted: pose neighbours never link the two directions, only the chain at the
    # U-turn does, so at most the class holding the U-turn has both directions
    assert mixed_classes(100.0) <= 1


def test_k_one_and_k_n():
    p = poses(np.column_stack([np.arange(5.0), np.zeros(5)]), EAST)
    f = np.arange(10, dtype=np.float32).reshape(5, 2)
    assert graph_labels(p, f, K=1).tolist() == [0] * 5
    assert graph_labels(p, f, K=5).tolist() == [0, 1, 2, 3, 4]
