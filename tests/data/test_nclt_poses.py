"""Pose helpers behind the loaders: cleaning, interpolation, subsampling; the NCLT GT reader."""

from __future__ import annotations

import numpy as np
import pytest

from vpcframe.data.errors import DataFormatError, MissingDataError
from vpcframe.data.nclt_layout import read_groundtruth
from vpcframe.data.poses import clean_track, interpolate_poses, subsample_indices
from vpcframe.types import Poses


def test_clean_track_drops_nan_sorts_dedups_unwraps():
    t = np.array([30.0, np.nan, 10.0, 20.0, 20.0, 40.0])
    x = np.array([3.0, 9.0, 1.0, 2.0, 99.0, np.nan])
    y = np.zeros(6)
    yaw = np.array([-3.0, 0.0, 3.0, 3.1, 0.0, 0.0])
    track = clean_track(t, x, y, yaw)
    assert (track.n_nan, track.n_duplicate) == (2, 1)
    np.testing.assert_array_equal(track.poses.utime, [10, 20, 30])
    np.testing.assert_array_equal(track.poses.xy[:, 0], [1.0, 2.0, 3.0])  # first of the pair
    # 3.1 -> -3.0 is a +0.18 rad turn through pi, not -6.1 rad.
    np.testing.assert_allclose(track.poses.yaw, [3.0, 3.1, -3.0 + 2 * np.pi])


def test_interpolation_inside_and_outside():
    track = clean_track(np.array([100, 200, 300]), np.array([0.0, 10.0, 30.0]), np.zeros(3),
                        np.array([np.pi - 0.1, -np.pi + 0.1, -np.pi + 0.3])).poses
    inside, p = interpolate_poses(track, np.array([50, 100, 150, 250, 300, 301]))
    np.testing.assert_array_equal(inside, [False, True, True, True, True, False])
    np.testing.assert_allclose(p.xy[:, 0], [0.0, 5.0, 20.0, 30.0])
    # Half-way between pi-0.1 and -pi+0.1 (0.2 rad apart through the seam) is +-pi.
    assert abs(abs(p.yaw[1]) - np.pi) < 1e-12
    assert np.all((p.yaw >= -np.pi) & (p.yaw < np.pi))


def test_interpolation_keeps_microsecond_precision_at_nclt_scale():
    t0 = 1_333_000_000_000_000
    track = Poses(np.array([t0, t0 + 2]), np.array([[0.0, 0.0], [2.0, 0.0]]), np.zeros(2))
    _, p = interpolate_poses(track, np.array([t0 + 1]))
    assert p.xy[0, 0] == 1.0


def test_subsample_every_nth_and_distance():
    xy = np.column_stack([np.cumsum([0, 1, 1, 0, 0, 0, 1, 1, 1, 1]), np.zeros(10)])
    p = Poses(np.arange(10), xy.astype(float), np.zeros(10))
    np.testing.assert_array_equal(subsample_indices(p, 1, 0.0), np.arange(10))
    np.testing.assert_array_equal(subsample_indices(p, 4), [0, 4, 8])
    # Travel: 0 1 2 2 2 2 3 4 5 6; >= 2 m between kept: 0 (0), 2 (2), 7 (4), 9 (6).
    np.testing.assert_array_equal(subsample_indices(p, 1, 2.0), [0, 2, 7, 9])
    np.testing.assert_array_equal(subsample_indices(p, 2, 2.0), [0, 2, 8])
    np.testing.assert_array_equal(subsample_indices(p, 1, 100.0), [0])


def test_subsample_greedy_property_on_random_track():
    rng = np.random.default_rng(0)
    xy = np.cumsum(rng.uniform(0, 1, (300, 2)) * (rng.random((300, 1)) < 0.7), axis=0)
    p = Poses(np.arange(300), xy, np.zeros(300))
    keep = subsample_indices(p, 1, 3.0)
    travel = p.travelled_distance()
    assert keep[0] == 0 and np.all(np.diff(travel[keep]) >= 3.0)
    # Nothing skipped could have been kept: the first image past each kept one by >= 3 m is next.
    for a, b in zip(keep[:-1], keep[1:]):
        assert np.all(travel[a + 1:b] - travel[a] < 3.0)


@pytest.mark.parametrize("every_nth, dist", [(0, 0.0), (1.5, 0.0), (1, -1.0), (1, np.inf)])
def test_subsample_validation(every_nth, dist):
    p = Poses(np.arange(2), np.zeros((2, 2)), np.zeros(2))
    with pytest.raises(ValueError):
        subsample_indices(p, every_nth, dist)


def test_read_groundtruth_errors(tmp_path):
    with pytest.raises(MissingDataError, match="gt.csv"):
        read_groundtruth(tmp_path / "gt.csv")
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    with pytest.raises(DataFormatError, match="empty"):
        read_groundtruth(empty)
    header = tmp_path / "header.csv"
    header.write_text("utime,x,y,z,roll,pitch,yaw\n1,0,0,0,0,0,0\n")
    with pytest.raises(DataFormatError, match="header.csv"):
        read_groundtruth(header)
    wide = tmp_path / "wide.csv"
    wide.write_text("1,0,0,0,0,0,0,0\n2,0,0,0,0,0,0,0\n")
    with pytest.raises(DataFormatError, match="has 8 columns, expected 7"):
        read_groundtruth(wide)


def test_read_groundtruth_values(tmp_path):
    f = tmp_path / "gt.csv"
    f.write_text("1333000000000000,NaN,NaN,NaN,NaN,NaN,NaN\n"
                 "1333000000000100,1.5,-2.5,0.1,0.0,0.0,0.25\n"
                 "1333000000000200,2.5,-3.5,0.1,0.0,0.0,0.5\n")
    track = read_groundtruth(f)
    assert track.n_nan == 1
    np.testing.assert_array_equal(track.poses.utime, [1333000000000100, 1333000000000200])
    np.testing.assert_allclose(track.poses.xy, [[1.5, -2.5], [2.5, -3.5]])
    np.testing.assert_allclose(track.poses.yaw, [0.25, 0.5])


def test_heading_from_track_directions_stops_and_ends():
    from vpcframe.data.poses import heading_from_track

    # stand still, go east, stop, go north-west
    xy = np.array([[0, 0], [0, 0], [0, 1], [0, 2], [0, 2], [0, 2], [0, 2], [-1, 1], [-2, 0]],
                  float)
    deg = np.degrees(heading_from_track(xy))
    assert deg[0] == deg[1] == 90.0          # before the first move: the first heading of travel
    np.testing.assert_allclose(deg[2:4], 90.0)
    assert deg[5] == deg[4]                  # stopped: unchanged
    np.testing.assert_allclose(deg[-1], -135.0)
    assert heading_from_track(np.zeros((0, 2))).shape == (0,)
    with pytest.raises(ValueError, match="never moves"):
        heading_from_track(np.ones((4, 2)))
