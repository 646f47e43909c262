"""``time`` and ``location``: hand-built trajectories with known answers."""

from __future__ import annotations

import numpy as np
from strategy_helpers import along_x

from vpcframe.strategies.cues import equal_intervals
from vpcframe.strategies.interval import IntervalConfig, LocationStrategy, TimeStrategy


def time_labels(t_s, K):
    return TimeStrategy(IntervalConfig(K=K)).partition(along_x(np.arange(len(t_s)), t_s=t_s), None, 0)


def location_labels(x, K):
    return LocationStrategy(IntervalConfig(K=K)).partition(along_x(x), None, 0)


def test_time_cuts_equal_durations_and_a_boundary_starts_the_next_interval():
    # span 10 s, K=2: [0, 5) and [5, 10]
    assert time_labels([0, 1, 4.999999, 5, 10], 2).tolist() == [0, 0, 0, 1, 1]
    assert time_labels([0, 2, 4, 6, 8, 10], 5).tolist() == [0, 1, 2, 3, 4, 4]


def test_time_empty_intervals_produce_no_class():
    # K=5 over 10 s: intervals [0,2) [2,4) [4,6) [6,8) [8,10]; only 0, 1 and 4 are occupied
    assert time_labels([0, 1, 2, 3, 10], 5).tolist() == [0, 0, 1, 1, 2]


def test_location_cuts_equal_travel_distances():
    # cumulative distance 0..10 m, K=2: [0, 5) and [5, 10]; a back-and-forth counts both ways
    assert location_labels([0, 1, 3, 3, 3, 4, 5, 10], 2).tolist() == [0, 0, 0, 0, 0, 0, 1, 1]
    assert location_labels([0, 4, 0, 4], 2).tolist() == [0, 0, 1, 1]  # travelled 0, 4, 8, 12


def test_location_empty_intervals_produce_no_class():
    assert location_labels([0, 1, 1, 1, 9, 10], 5).tolist() == [0, 0, 0, 0, 1, 1]


def test_a_single_timestamp_or_position_is_one_class():
    assert time_labels([3, 3, 3], 3).tolist() == [0, 0, 0]
    assert location_labels([7, 7, 7], 2).tolist() == [0, 0, 0]


def test_long_stop_costs_time_classes_but_not_location_classes():
    # drive 100 m at 1 m/s, stand still for 100 s (5 Hz), drive 100 m more
    drive1 = np.arange(0, 100, 0.2)
    stop = np.full(500, 100.0)
    drive2 = np.arange(100, 200, 0.2) + 0.2
    x = np.concatenate([drive1, stop, drive2])
    t = np.arange(len(x)) * 0.2
    on_stop = np.zeros(len(x), dtype=bool)
    on_stop[len(drive1) : len(drive1) + len(stop)] = True
    K = 10

    def classes_only_on_stop(labels):
        return sorted(set(labels[on_stop]) - set(labels[~on_stop]))

    by_time = time_labels(t, K)
    by_location = location_labels(x, K)
    # the stop lasts a third of the time: 10 intervals of 30 s spend 2-3 whole classes on it
    assert len(classes_only_on_stop(by_time)) >= 2
    assert len(classes_only_on_stop(by_location)) == 0
    assert len(set(by_location[on_stop])) == 1  # the stop is one point on the distance axis
    assert by_location.max() + 1 == K  # no interval of distance is empty


def test_equal_intervals_integer_and_float_agree_away_from_rounding():
    rng = np.random.default_rng(0)
    t = np.sort(rng.integers(0, 10**12, 500))
    for K in (1, 3, 7, 100):
        exact = equal_intervals(t, K)
        approx = equal_intervals(t.astype(np.float64), K)
        assert exact.min() == 0 and exact.max() == K - 1  # the last value closes interval K-1
        assert np.mean(exact == approx) > 0.99
        # interval k holds exactly the values in [t0 + k L / K, t0 + (k + 1) L / K)
        span = t[-1] - t[0]
        lower = t[0] + (exact * span + K - 1) // K
        assert np.all(t >= lower)
