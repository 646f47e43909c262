from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vpcframe.metrics.ranking import gt_ranks, top_classes


def _reference_order(logits: np.ndarray) -> np.ndarray:
    return np.argsort(-logits, axis=1, kind="stable")


def test_gt_rank_counts_higher_scores_and_ties_at_lower_index():
    logits = np.array([[1.0, 3.0, 3.0, 0.0], [2.0, 2.0, 2.0, 2.0], [5.0, 1.0, 1.0, 1.0]])
    # row 0, gt 2: class 1 scores the same and has a lower index -> rank 1
    # row 1, gt 3: all tied, three lower indices -> rank 3; row 2 invalid
    assert gt_ranks(logits, np.array([2, 3, -1])).tolist() == [1, 3, -1]
    assert gt_ranks(logits, np.array([1, 0, 0])).tolist() == [0, 0, 0]


def test_top_classes_orders_ties_by_index_and_clamps_k():
    logits = np.array([[1.0, 3.0, 3.0], [0.0, 0.0, 0.0]])
    assert top_classes(logits, 2).tolist() == [[1, 2], [0, 1]]
    assert top_classes(logits, 10).tolist() == [[1, 2, 0], [0, 1, 2]]
    assert top_classes(logits, 1).tolist() == [[1], [0]]
    with pytest.raises(ValueError, match="k must be >= 1"):
        top_classes(logits, 0)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    m=st.integers(1, 30),
    c=st.integers(1, 25),
    k=st.integers(1, 30),
    block=st.integers(1, 200),
)
def test_rank_and_top_agree_with_stable_argsort(seed, m, c, k, block):
    rng = np.random.default_rng(seed)
    logits = rng.integers(-2, 3, (m, c)).astype(np.float32)  # many ties
    gt = rng.integers(-1, c, m)
    order = _reference_order(logits)
    expected_rank = np.array(
        [int(np.flatnonzero(order[i] == g)[0]) if g >= 0 else -1 for i, g in enumerate(gt)]
    )
    np.testing.assert_array_equal(gt_ranks(logits, gt, block_elements=block), expected_rank)
    np.testing.assert_array_equal(
        top_classes(logits, k, block_elements=block), order[:, : min(k, c)]
    )
