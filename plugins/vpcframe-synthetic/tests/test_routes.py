"""Routes and timing: revisits, stops, variable speed, partial overlap, opposite directions."""

from __future__ import annotations

import numpy as np
from synthetic_helpers import plans

from vpcframe.api import Poses, heading_difference_deg, match_to_training


def _poses(plan) -> Poses:
    return Poses(plan.image_utime, plan.image_xy, plan.image_yaw)


def test_image_clock_is_about_the_preset_rate_and_sorted():
    train, test = plans()
    for plan in (train, test):
        dt = np.diff(plan.image_utime) / 1e6
        assert (dt > 0).all()
        assert abs(np.median(dt) - 1 / 1.5) < 0.01  # tiny: 1.5 Hz
        gt = plan.gt_rows
        assert gt[0, 0] < plan.image_utime[0] and plan.image_utime[-1] <= gt[-1, 0]


def test_train_route_stops_and_speed_varies():
    train, _ = plans()
    t = (train.image_utime - train.image_utime[0]) / 1e6
    step = np.linalg.norm(np.diff(train.image_xy, axis=0), axis=1)
    speed = step / np.diff(t)
    inner = slice(len(speed) // 10, len(speed) * 9 // 10)  # away from the start/end standstill
    assert (speed[inner] < 0.02).sum() >= 3  # it stops on the way
    moving = speed[speed > 0.2]
    assert moving.std() / moving.mean() > 0.12  # and does not drive at one speed
    # Hence equal-time and equal-distance intervals cut the route differently: the
    # distance driven in equal time intervals varies, and images fall in other intervals.
    K = 10
    d = np.concatenate([[0.0], np.cumsum(step)])
    by_time = np.minimum((t / t[-1] * K).astype(int), K - 1)
    by_dist = np.minimum((d / d[-1] * K).astype(int), K - 1)
    per_bin = np.array([np.ptp(d[by_time == k]) for k in range(K)])
    assert per_bin.max() > 1.3 * per_bin.min()
    assert np.mean(by_time != by_dist) > 0.05


def test_train_route_revisits_places_both_ways():
    train, _ = plans()
    xy, yaw = train.image_xy, train.image_yaw
    d = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))])
    close = np.linalg.norm(xy[:, None] - xy[None], axis=2) < 3.0
    apart = np.abs(d[:, None] - d[None]) > 40.0  # separated by 40 m of driving
    heading = heading_difference_deg(yaw[:, None], yaw[None])
    assert (close & apart & (heading < 30)).any()  # a loop: same place, same direction
    assert (close & apart & (heading > 150)).any()  # out and back: same place, other way


def test_routes_overlap_partly_and_include_opposite_directions():
    train, test = plans()
    match = match_to_training(_poses(train), _poses(test), 20.0, 18.0)
    valid = (match >= 0).mean()
    assert 0.6 < valid < 0.98  # mostly the same places, not all of them
    # Each route drives paths the other does not (the tiny campus is small: within 18 m of
    # the other route is almost everywhere, so "not driven" is "no image within 5 m").
    dist = np.linalg.norm(train.image_xy[:, None] - test.image_xy[None], axis=2)
    assert (dist.min(axis=1) > 5.0).mean() > 0.05
    assert (dist.min(axis=0) > 5.0).mean() > 0.05
    # Somewhere the test robot drives where the training robot drove the other way.
    dist = np.linalg.norm(test.image_xy[:, None] - train.image_xy[None], axis=2)
    heading = heading_difference_deg(test.image_yaw[:, None], train.image_yaw[None])
    assert ((dist < 5.0) & (heading > 150)).any(axis=1).mean() > 0.02


def test_ground_truth_rows_are_nclt_like():
    train, _ = plans()
    gt = train.gt_rows
    assert gt.shape[1] == 7
    assert np.isnan(gt[:5, 1:]).all() and np.isfinite(gt[:, 0]).all()
    assert np.isfinite(gt[20:]).all()
    hz = 1e6 / np.median(np.diff(gt[:, 0]))
    assert 50 <= hz <= 150
    assert 1.33e15 < gt[0, 0] < 1.34e15  # NCLT-like utime for 2012-03-31
