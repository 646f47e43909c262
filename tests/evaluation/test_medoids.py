from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.distance import cdist

from vpcframe.metrics.medoids import class_medoids


def _brute_force(xy, labels, n_classes):
    index = np.full(n_classes, -1)
    for c in range(n_classes):
        members = np.flatnonzero(labels == c)
        if len(members):
            sums = cdist(xy[members], xy[members]).sum(axis=1)
            index[c] = members[np.argmin(sums)]
    return index


def test_medoids_by_hand():
    # Class 0 on a line at 0, 1, 2, 10: sums 13, 11, 11, 27 -> tie between x=1 and x=2,
    # the lower training index (x=1, index 1) wins. Class 1: a right triangle plus its
    # hypotenuse midpoint, shifted by 100 m; sums 10.8, 12.5, 12.5, 8.5. Class 2 is empty.
    xy = np.array(
        [[0, 0], [1, 0], [2, 0], [10, 0], [0, 0], [4, 0], [0, 4], [2, 2]], dtype=float
    ) + np.array([[0, 0]] * 4 + [[100, 100]] * 4)
    labels = np.array([0, 0, 0, 0, 1, 1, 1, 1])
    result = class_medoids(xy, labels, n_classes=3)
    assert result.index.tolist() == [1, 7, -1]
    np.testing.assert_array_equal(result.xy[:2], [[1, 0], [102, 102]])
    assert np.isnan(result.xy[2]).all()


@pytest.mark.parametrize("block_elements", [1, 7, 64, 1 << 22])
def test_medoids_are_exact_whatever_the_memory_block(block_elements):
    rng = np.random.default_rng(0)
    sizes = [1, 2, 3, 5, 8, 40, 120]
    labels = np.concatenate([np.full(n, c) for c, n in enumerate(sizes)])
    rng.shuffle(labels)
    xy = rng.normal(0, 30, (len(labels), 2))
    expected = _brute_force(xy, labels, len(sizes))
    got = class_medoids(xy, labels, block_elements=block_elements, progress=False)
    np.testing.assert_array_equal(got.index, expected)
    np.testing.assert_array_equal(got.xy, xy[expected])


def test_medoid_ties_go_to_the_lowest_training_index_in_both_paths():
    # A robot standing still: every image of a class at the same place, so every sum is 0.
    # Class 0 (4 images, batched path) and class 1 (40 images, cdist path) are interleaved.
    labels = np.array([1, 0] * 4 + [1] * 36)
    xy = np.where(labels[:, None] == 0, [[5.0, 5.0]], [[-3.0, 2.0]])
    for block in (1, 1 << 22):
        assert class_medoids(xy, labels, block_elements=block).index.tolist() == [1, 0]
    # Four corners of a square (equal sums up to rounding): the first of them wins.
    square = np.array([[1, 1], [0, 0], [1, 0], [0, 1]], dtype=float)
    assert class_medoids(square, np.zeros(4, dtype=int)).index.tolist() == [0]


def test_bad_inputs_are_rejected():
    with pytest.raises(ValueError, match="xy must be"):
        class_medoids(np.zeros((3, 3)), np.zeros(3, dtype=int))
    with pytest.raises(ValueError, match="labels must lie in"):
        class_medoids(np.zeros((3, 2)), np.array([0, 1, 5]), n_classes=2)
    with pytest.raises(ValueError, match="block_elements"):
        class_medoids(np.zeros((3, 2)), np.zeros(3, dtype=int), block_elements=0)
