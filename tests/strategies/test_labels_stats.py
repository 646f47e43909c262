"""Label numbering helpers and the partition statistics."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vpcframe.strategies.labels import group_labels, relabel_first_appearance
from vpcframe.strategies.stats import partition_stats


def test_relabel_numbers_by_first_appearance():
    assert relabel_first_appearance(np.array([7, 7, 3, 9, 3, 7])).tolist() == [0, 0, 1, 2, 1, 0]


def test_group_labels_combine_keys():
    a = np.array([0, 0, 1, 1, 0])
    b = np.array([5, 6, 5, 5, 5])
    assert group_labels(a, b).tolist() == [0, 1, 2, 2, 0]


@settings(max_examples=50, deadline=None)
@given(st.lists(st.integers(-5, 40), min_size=1, max_size=60))
def test_relabel_keeps_the_grouping_and_is_contiguous(raw):
    raw = np.array(raw)
    labels = relabel_first_appearance(raw - raw.min())
    assert set(labels.tolist()) == set(range(len(set(raw.tolist()))))
    same = raw[:, None] == raw[None, :]
    assert np.array_equal(same, labels[:, None] == labels[None, :])


def test_partition_stats_reference():
    stats = partition_stats(np.array([0, 0, 0, 1, 2, 2, 1, 0]))
    assert stats == {"n_classes": 3.0, "size_min": 2.0, "size_median": 2.0, "size_max": 4.0}
    assert all(isinstance(v, float) for v in stats.values())
    assert partition_stats(np.array([0, 1, 1, 2, 2, 2]))["size_median"] == 2.0
    assert partition_stats(np.array([0, 1, 1, 1]))["size_median"] == 2.0  # mean of 1 and 3
    assert partition_stats(np.zeros(0, dtype=np.int64))["n_classes"] == 0.0


def test_partition_stats_rejects_negative_labels():
    with pytest.raises(ValueError):
        partition_stats(np.array([0, -1]))
