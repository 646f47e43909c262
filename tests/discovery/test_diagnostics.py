"""Place purity of a partition and of k-means on descriptors (vpcframe/discovery/diagnostics.py)."""

from __future__ import annotations

import numpy as np
import pytest

from vpcframe.config.schema import GroundTruthConfig
from vpcframe.discovery.diagnostics import feature_cluster_purity, place_purity, round_diagnostics
from vpcframe.types import Poses


def route(n: int = 200, spacing_m: float = 1.0, yaw: float = 0.0) -> Poses:
    """``n`` images along the x axis, ``spacing_m`` apart, all facing ``yaw``."""
    return Poses(np.arange(n, dtype=np.int64) * 100_000,
                 np.column_stack([np.arange(n) * spacing_m, np.zeros(n)]),
                 np.full(n, yaw))


def test_compact_classes_are_pure():
    poses = route()
    labels = np.arange(200) // 10  # 10 m long classes: everything within 5 m of the medoid
    values = place_purity(poses, labels, max_distance_m=18.0, max_heading_deg=20.0)
    assert values["place_purity"] == 1.0
    assert values["medoid_dist_median_m"] <= 3.0 and values["medoid_heading_median_deg"] == 0.0


def test_a_class_of_two_far_places_is_half_pure():
    poses = route(spacing_m=5.0)  # 1 km of route
    # class c holds images c and c + 100: two places ~500 m apart
    labels = np.arange(200) % 100
    values = place_purity(poses, labels, max_distance_m=18.0, max_heading_deg=20.0)
    assert values["place_purity"] == pytest.approx(0.5)
    assert values["medoid_dist_median_m"] == pytest.approx(250.0, rel=0.01)


def test_opposite_headings_at_one_place_are_not_one_place():
    forth, back = route(100), route(100, yaw=np.pi)
    poses = Poses(np.arange(200, dtype=np.int64), np.vstack([forth.xy, back.xy]),
                  np.concatenate([forth.yaw, back.yaw]))
    by_position = np.concatenate([np.arange(100) // 10] * 2)  # both directions in one class
    assert place_purity(poses, by_position, 18.0, 20.0)["place_purity"] == pytest.approx(0.5)
    by_direction = np.concatenate([np.arange(100) // 10, 10 + np.arange(100) // 10])
    assert place_purity(poses, by_direction, 18.0, 20.0)["place_purity"] == 1.0
    # a looser heading bound accepts the merged classes
    assert place_purity(poses, by_position, 18.0, 180.0)["place_purity"] == 1.0


def test_features_that_encode_the_place_cluster_into_pure_places():
    rng = np.random.default_rng(0)
    poses = route()
    place = np.arange(200) // 10
    encoding = np.eye(20)[place] + 0.05 * rng.standard_normal((200, 20))
    assert feature_cluster_purity(encoding, poses, 20, 18.0, 20.0, seed=0) == 1.0
    noise = rng.standard_normal((200, 20))
    assert feature_cluster_purity(noise, poses, 20, 18.0, 20.0, seed=0) < 0.5
    # deterministic with a seed
    assert feature_cluster_purity(noise, poses, 20, 18.0, 20.0, seed=3) == \
        feature_cluster_purity(noise, poses, 20, 18.0, 20.0, seed=3)


def test_round_diagnostics_names_and_the_features_value_only_with_features():
    poses = route()
    labels = np.arange(200) // 10
    gt = GroundTruthConfig()
    without = round_diagnostics(poses, labels, gt)
    assert set(without) == {"partition/place_purity", "partition/medoid_dist_median_m",
                            "partition/medoid_heading_median_deg"}
    features = np.eye(20)[labels]
    assert round_diagnostics(poses, labels, gt, features)["discovery/feature_place_purity"] == 1.0


def test_bad_input_is_named():
    poses = route(10)
    with pytest.raises(ValueError, match=r"labels must have one entry per pose \(10\), got 9"):
        place_purity(poses, np.zeros(9, dtype=int), 18.0, 20.0)
    with pytest.raises(ValueError, match=r"features must be \(N, D\) with N = 10"):
        feature_cluster_purity(np.zeros((9, 3)), poses, 2, 18.0, 20.0)
    with pytest.raises(ValueError, match=r"n_clusters must be in \[1, 10\], got 11"):
        feature_cluster_purity(np.ones((10, 3)), poses, 11, 18.0, 20.0)
