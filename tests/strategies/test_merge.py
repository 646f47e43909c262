"""The min-class-size merge rule on ordered runs of one appearance cluster."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from vpcframe.strategies.merge import merge_small_neighbours


def merge(runs, min_size):
    """runs: list of (first, last, size) in cue order."""
    lo, hi, sizes = (np.array(v, dtype=float) for v in zip(*runs))
    return merge_small_neighbours(lo, hi, sizes.astype(int), min_size).tolist()


def test_small_run_joins_the_neighbour_with_the_smaller_gap():
    assert merge([(0, 4, 5), (6, 6, 1), (7, 9, 3)], 2) == [0, 2, 2]  # gap 2 vs 1
    assert merge([(0, 4, 5), (5, 6, 1), (9, 9, 3)], 2) == [0, 0, 2]  # gap 1 vs 3


def test_tie_goes_to_the_previous_run():
    assert merge([(0, 4, 5), (6, 6, 1), (8, 9, 5)], 2) == [0, 0, 2]


def test_first_and_last_runs_have_one_neighbour():
    assert merge([(0, 0, 1), (10, 20, 5), (100, 100, 1)], 2) == [1, 1, 1]


def test_smallest_is_merged_first_and_merged_runs_are_reconsidered():
    # sizes 2, 1, 5 with min 4: the 1 joins its nearer neighbour (the previous, gap 1 vs 2); the
    # merged run (3) is still small and joins the last run
    assert merge([(0, 1, 2), (2, 2, 1), (4, 8, 5)], 4) == [2, 2, 2]
    # with min 3 the merged run (size 3) is big enough and stays
    assert merge([(0, 1, 2), (2, 2, 1), (4, 8, 5)], 3) == [0, 0, 2]
    # sizes 2, 1, 2 with min 3: after the 1 joins the first run, the last run (2) is the
    # smallest and joins it in turn
    assert merge([(0, 1, 2), (2, 2, 1), (4, 5, 2)], 3) == [0, 0, 0]


def test_a_lone_small_run_stays():
    assert merge([(0, 3, 2)], 10) == [0]


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(1, 6), st.integers(0, 5)), min_size=1, max_size=30),
       st.integers(1, 8))
def test_merged_classes_are_contiguous_runs_and_big_enough(spec, min_size):
    sizes = np.array([s for s, _ in spec])
    gaps = np.array([g for _, g in spec], dtype=float)
    lo = np.cumsum(gaps + np.r_[0, sizes[:-1]])  # runs laid out along the cue
    hi = lo + sizes - 1
    owner = merge_small_neighbours(lo, hi, sizes, min_size)
    assert np.all(owner[owner] == owner)  # owners are survivors
    # each survivor owns a contiguous block of runs
    for survivor in np.unique(owner):
        members = np.flatnonzero(owner == survivor)
        assert np.all(np.diff(members) == 1)
    totals = np.bincount(owner, weights=sizes)[np.unique(owner)]
    if len(totals) > 1:
        assert np.all(totals >= min_size)
    assert totals.sum() == sizes.sum()
