"""Ground truth of test images: hand-worked cases of the rule in docs/METHOD.md and brute-force comparison."""

from __future__ import annotations

import numpy as np
import pytest

from vpcframe.geometry import heading_difference_deg
from vpcframe.groundtruth import (
    DISTANCE_TOLERANCE_M,
    HEADING_TOLERANCE_DEG,
    ground_truth_labels,
    match_to_training,
)
from vpcframe.types import Poses


def poses(xy, yaw_deg) -> Poses:
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    return Poses(np.arange(len(xy), dtype=np.int64), xy, np.radians(np.asarray(yaw_deg, float)))


def brute_force(train: Poses, test: Poses, max_heading_deg=20.0, max_distance_m=18.0):
    """The rule written plainly, one test image at a time."""
    out = np.full(len(test), -1, dtype=np.int64)
    for j in range(len(test)):
        best, best_d = -1, np.inf
        for i in range(len(train)):
            hd = heading_difference_deg(train.yaw[i], test.yaw[j])
            if hd > max_heading_deg + HEADING_TOLERANCE_DEG:
                continue
            dx, dy = train.xy[i] - test.xy[j]
            d = np.sqrt(dx * dx + dy * dy)
            if d < best_d:
                best, best_d = i, d
        if best >= 0 and best_d <= max_distance_m + DISTANCE_TOLERANCE_M:
            out[j] = best
    return out


def test_exactly_20_degrees_is_a_candidate_just_over_is_not():
    train = poses([[0, 0]], [0.0])
    test = poses([[1, 0], [1, 0], [1, 0], [1, 0]], [20.0, -20.0, 20.0001, -20.0001])
    np.testing.assert_array_equal(match_to_training(train, test), [0, 0, -1, -1])


@pytest.mark.parametrize("base", [0.0, 37.0, 170.0, -170.0, 179.0, -100.0])
def test_heading_boundary_at_any_base_heading(base):
    train = poses([[0, 0]], [base])
    test = poses([[0, 1]] * 4, [base + 20.0, base - 20.0, base + 20.001, base - 20.001])
    np.testing.assert_array_equal(match_to_training(train, test), [0, 0, -1, -1])


def test_exactly_18_metres_is_valid_just_over_is_not():
    train = poses([[0, 0]], [0.0])
    # (10.8, 14.4) is 18 m away too, through a rounding-prone sqrt.
    test = poses([[18, 0], [10.8, 14.4], [18.0001, 0], [0, -18.001]], [0, 0, 0, 0])
    np.testing.assert_array_equal(match_to_training(train, test), [0, 0, -1, -1])


def test_across_the_180_degree_seam():
    train = poses([[0, 0], [5, 0]], [179.0, 0.0])
    test = poses([[4, 0], [4, 0], [4, 0]], [-179.0, -161.0, -160.0])
    # -179 is 2 deg from 179: candidate, although the 0-deg image is nearer.
    # -161 is 20 deg from 179 (through the seam): still a candidate; -160 is 21 deg from 179
    # and 160 deg from 0: no candidate at all.
    np.testing.assert_array_equal(match_to_training(train, test), [0, 0, -1])
    assert heading_difference_deg(np.radians(179.0), np.radians(-179.0)) == pytest.approx(2.0)


def test_yaw_range_does_not_matter():
    train = poses([[0, 0]], [10.0])
    test = poses([[1, 0], [1, 0]], [10.0 + 360.0, 10.0 - 720.0])
    np.testing.assert_array_equal(match_to_training(train, test), [0, 0])


def test_nearest_with_wrong_heading_loses_to_farther_right_heading():
    train = poses([[1, 0], [0, 1], [10, 0], [12, 0]], [90.0, -150.0, 15.0, 0.0])
    test = poses([[0, 0]], [0.0])
    np.testing.assert_array_equal(match_to_training(train, test), [2])


def test_right_heading_but_too_far_is_invalid_even_if_wrong_heading_is_near():
    train = poses([[1, 0], [30, 0]], [180.0, 0.0])
    test = poses([[0, 0]], [0.0])
    np.testing.assert_array_equal(match_to_training(train, test), [-1])


def test_many_wrong_heading_neighbours_before_the_match():
    # 200 near images facing the wrong way crowd the k-nearest search; the match is past them.
    rng = np.random.default_rng(3)
    near = rng.uniform(-2, 2, (200, 2))
    train = poses(np.vstack([near, [[15, 0]]]), np.r_[np.full(200, 25.0), 5.0])
    test = poses([[0, 0]], [0.0])
    np.testing.assert_array_equal(match_to_training(train, test), [200])


def test_ties_go_to_the_lowest_index():
    train = poses([[1, 0], [-1, 0], [0, 1], [1, 0]], [0, 0, 0, 0])
    test = poses([[0, 0]], [0.0])
    np.testing.assert_array_equal(match_to_training(train, test), [0])
    # Forty images stacked on one spot: the first one wins.
    stack = poses(np.tile([[3.0, 4.0]], (40, 1)), np.zeros(40))
    np.testing.assert_array_equal(match_to_training(stack, test), [0])


def test_custom_bounds_and_empty_inputs():
    train = poses([[0, 0], [2, 0]], [0.0, 100.0])
    test = poses([[2, 0]], [0.0])
    assert match_to_training(train, test, max_heading_deg=180.0)[0] == 1
    assert match_to_training(train, test, max_distance_m=1.0)[0] == -1
    assert match_to_training(train, test, max_heading_deg=0.0)[0] == 0
    empty = poses(np.zeros((0, 2)), [])
    assert match_to_training(empty, test).tolist() == [-1]
    out = match_to_training(train, empty)
    assert out.shape == (0,) and out.dtype == np.int64


@pytest.mark.parametrize("seed", range(6))
def test_matches_brute_force_on_random_sessions(seed):
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(50, 300)), int(rng.integers(50, 200))
    extent = [10.0, 40.0, 150.0][seed % 3]
    snap = seed % 2 == 1  # snapped values make exact ties and exact 20 deg / 18 m boundaries

    def make(k):
        xy = rng.uniform(0, extent, (k, 2))
        yaw = rng.uniform(-180, 180, k)
        if snap:
            xy, yaw = np.round(xy / 6.0) * 6.0, np.round(yaw / 10.0) * 10.0
        return poses(xy, yaw)

    train, test = make(n), make(m)
    for h, d in [(20.0, 18.0), (5.0, 6.0), (45.0, 1000.0), (180.0, 12.0)]:
        fast = match_to_training(train, test, h, d)
        assert fast.dtype == np.int64 and fast.shape == (m,)
        np.testing.assert_array_equal(fast, brute_force(train, test, h, d))


def test_validation():
    p = poses([[0, 0]], [0.0])
    with pytest.raises(ValueError, match="max_heading_deg"):
        match_to_training(p, p, max_heading_deg=-1.0)
    with pytest.raises(ValueError, match="max_distance_m"):
        match_to_training(p, p, max_distance_m=float("nan"))
    bad = Poses(np.array([0]), np.array([[np.nan, 0.0]]), np.array([0.0]))
    with pytest.raises(ValueError, match="finite"):
        match_to_training(bad, p)


def test_ground_truth_labels():
    labels = np.array([4, 4, 7, 0])
    out = ground_truth_labels(np.array([2, -1, 0, 3, -1]), labels)
    np.testing.assert_array_equal(out, [7, -1, 4, 0, -1])
    assert out.dtype == np.int64
    assert ground_truth_labels(np.zeros(0, np.int64), labels).shape == (0,)
    with pytest.raises(ValueError, match="-1..3"):
        ground_truth_labels(np.array([4]), labels)
    with pytest.raises(ValueError, match="-1..3"):
        ground_truth_labels(np.array([-2]), labels)
    with pytest.raises(ValueError, match="integers"):
        ground_truth_labels(np.array([0.5]), labels)
