"""``time_appearance`` / ``location_appearance``: known answers, including the merge rule."""

from __future__ import annotations

import numpy as np
import pytest
from strategy_helpers import along_x, two_appearances

from vpcframe.strategies.appearance_interval import (
    AppearanceIntervalConfig,
    LocationAppearanceStrategy,
    TimeAppearanceStrategy,
    split_clusters_by_intervals,
)

#: 12 images one second apart. A small A-run at index 3 that is near the next A-run in distance
#: (x jumps 2 -> 5) but near the previous one in time; B images stand still at x = 5.5.
X = [0, 1, 2, 5, 5.5, 5.5, 5.5, 5.5, 5.5, 6, 7, 9]
IS_B = [False, False, False, False, True, True, True, True, True, False, False, False]


def run(cls, min_class_size, K=3, **kwargs):
    cfg = AppearanceIntervalConfig(K=K, n_appearance=2, min_class_size=min_class_size, **kwargs)
    return cls(cfg).partition(along_x(X), two_appearances(IS_B), seed=0).tolist()


def test_location_appearance_merges_a_small_run_into_the_neighbour_nearest_in_distance():
    # distance 0..9 m, K=3: [0,3) [3,6) [6,9]. A∩I0 = {0,1,2}; A∩I1 = {3} (x=5); A∩I2 = {9,10,11};
    # B∩I1 = {4..8}. {3} is 3 m after index 2 but only 1 m before index 9: it joins A∩I2.
    assert run(LocationAppearanceStrategy, min_class_size=2) == [0, 0, 0, 1, 2, 2, 2, 2, 2, 1, 1, 1]
    assert run(LocationAppearanceStrategy, min_class_size=1) == [0, 0, 0, 1, 2, 2, 2, 2, 2, 3, 3, 3]


def test_time_appearance_splits_by_time_and_merges_into_the_neighbour_nearest_in_time():
    # time 0..11 s, K=3: [0,3.67) [3.67,7.33) [7.33,11]. A∩I0 = {0..3}; B∩I1 = {4..7};
    # B∩I2 = {8} (one image) joins its only neighbour in B; A∩I2 = {9,10,11}.
    assert run(TimeAppearanceStrategy, min_class_size=2) == [0, 0, 0, 0, 1, 1, 1, 1, 1, 2, 2, 2]
    assert run(TimeAppearanceStrategy, min_class_size=1) == [0, 0, 0, 0, 1, 1, 1, 1, 2, 3, 3, 3]


def test_empty_intersections_produce_no_class():
    # K=11 time intervals of 1 s but only two appearance runs per interval at most
    labels = run(TimeAppearanceStrategy, min_class_size=1, K=11)
    assert max(labels) + 1 == 11  # 12 images in 11 intervals: exactly 11 non-empty intersections


def test_a_cluster_smaller_than_min_class_size_stays_one_class():
    # B has 5 images; with min_class_size=10 every A piece merges into one A class, B stays
    assert run(TimeAppearanceStrategy, min_class_size=10) == [0, 0, 0, 0, 1, 1, 1, 1, 1, 0, 0, 0]


@pytest.mark.parametrize("kmeans", ["full", "minibatch"])
@pytest.mark.parametrize("pca_dim", [None, 1])
@pytest.mark.parametrize("normalize", [False, True])
def test_options_do_not_change_an_unambiguous_answer(kmeans, pca_dim, normalize):
    expected = [0, 0, 0, 1, 2, 2, 2, 2, 2, 1, 1, 1]
    got = run(LocationAppearanceStrategy, 2, kmeans=kmeans, pca_dim=pca_dim, normalize=normalize)
    assert got == expected


def test_split_clusters_by_intervals_reference():
    clusters = np.array([0, 0, 1, 0, 1, 1, 0])
    intervals = np.array([0, 0, 0, 1, 1, 2, 2])
    cue = np.arange(7, dtype=float)
    assert split_clusters_by_intervals(clusters, intervals, cue, 1).tolist() == [0, 0, 1, 2, 3, 4, 5]
    # min 2: cluster 0 pieces {0,1} {3} {6}: {3} is 2 after 1 and 3 before 6 -> joins {0,1};
    # then {6} (size 1) joins the merged {0,1,3}. Cluster 1 pieces {2} {4} {5}: {2} joins {4}
    # (gap 2, only neighbour), then {5} (size 1, the smaller) joins {2,4}.
    assert split_clusters_by_intervals(clusters, intervals, cue, 2).tolist() == [0, 0, 1, 0, 1, 1, 0]


def test_features_are_required_and_checked():
    strategy = TimeAppearanceStrategy(AppearanceIntervalConfig(K=2, n_appearance=2))
    p = along_x(X)
    with pytest.raises(ValueError, match="needs appearance features"):
        strategy.partition(p, None, 0)
    with pytest.raises(ValueError, match=r"shape \(12, D\)"):
        strategy.partition(p, np.zeros((11, 3), np.float32), 0)
    bad = np.zeros((12, 3), np.float32)
    bad[4, 1] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        strategy.partition(p, bad, 0)


def test_float64_features_give_the_same_answer_as_float32():
    p = along_x(X)
    f = two_appearances(IS_B)
    s = LocationAppearanceStrategy(AppearanceIntervalConfig(K=3, n_appearance=2, min_class_size=2))
    np.testing.assert_array_equal(s.partition(p, f, 0), s.partition(p, f.astype(np.float64), 0))
