"""``adaptive_cells``: quadtree splits by count, stops, small cells, heading sectors."""

from __future__ import annotations

import numpy as np
import pytest
from strategy_helpers import EAST, join, poses, street_pass

from vpcframe.strategies.adaptive_cells import AdaptiveCellsConfig, AdaptiveCellsStrategy
from vpcframe.strategies.quadtree import Square, quadtree_leaves


def cells(p, **kwargs):
    return AdaptiveCellsStrategy(AdaptiveCellsConfig(**kwargs)).partition(p, None, 0)


def lattice(n_side: int) -> np.ndarray:
    g = np.arange(n_side, dtype=float)
    return np.array([(x, y) for x in g for y in g])


def test_a_full_cell_is_split_into_quadrants_until_it_fits():
    xy = lattice(8)  # 64 points, bounding square side 7, halves at 3.5
    p = poses(xy, EAST)
    four = cells(p, img_max=16, img_min=1)
    assert np.bincount(four).tolist() == [16] * 4
    for c in range(4):  # each class is one 4 x 4 block of the lattice
        block = xy[four == c]
        assert np.ptp(block[:, 0]) == 3 and np.ptp(block[:, 1]) == 3
    sixteen = cells(p, img_max=15, img_min=1)
    assert np.bincount(sixteen).tolist() == [4] * 16


def test_uneven_density_gives_small_cells_where_images_are_dense():
    rng = np.random.default_rng(0)
    dense = rng.uniform(0, 10, (200, 2))
    sparse = rng.uniform(0, 100, (40, 2))
    xy = np.concatenate([dense, sparse])
    labels = cells(poses(xy, EAST), img_max=30, img_min=1)
    assert np.bincount(labels).max() <= 30
    extent = np.array([np.ptp(xy[labels == c], axis=0).max() for c in range(labels.max() + 1)])
    dense_only = sorted(set(labels[:200]) - set(labels[200:]))
    sparse_only = sorted(set(labels[200:]) - set(labels[:200]))
    assert len(dense_only) >= 200 // 30 - 1 and len(sparse_only) >= 1
    assert np.median(extent[dense_only]) < np.median(extent[sparse_only]) / 2


def test_a_stop_cannot_split_below_min_cell_m():
    xy = np.concatenate([np.zeros((300, 2)), lattice(5) * 10.0])
    labels = cells(poses(xy, EAST), img_max=10, img_min=1, min_cell_m=1.0)
    assert len(set(labels[:300])) == 1  # the 300 images of the stop are one class
    assert np.bincount(labels).max() >= 300


def test_small_leaves_join_their_nearest_kept_class():
    # three 4 x 4 blocks in three quadrants of the bounding square, one image alone in the fourth
    block = lattice(4) - 1.5
    xy = np.concatenate([block + (10, 10), block + (10, 30), block + (30, 10), [[35.0, 22.0]]])
    for mode in ("merge", "drop"):
        labels = cells(poses(xy, EAST), img_max=16, img_min=2, small_classes=mode)
        assert labels.max() + 1 == 3
        assert labels[-1] == labels[32]  # the block centred at (30, 10), 13 m away (others 26 m)


def test_heading_bins_separate_the_two_directions_of_a_street():
    east = street_pass(0, 99, x=0.0)
    west = street_pass(99, 0, x=0.0)
    p = join(east, west)
    with_heading = cells(p, img_max=25, img_min=1, heading_bins=2)
    assert not set(with_heading[:100]) & set(with_heading[100:])
    without = cells(p, img_max=50, img_min=1, heading_bins=1)
    assert set(without[:100]) == set(without[100:])


def test_quadtree_leaf_order_is_depth_first_and_boundaries_go_up():
    xy = np.array([[0.0, 0.0], [1.0, 1.0], [0.5, 0.5], [0.0, 1.0]])
    leaves = quadtree_leaves(xy, Square(0.0, 0.0, 1.0), max_images=1, min_side=0.01)
    # (0.5, 0.5) is on both half-lines: it belongs to the upper-right quadrant, with (1, 1)
    assert leaves[0] != leaves[2] and leaves[3] not in (leaves[0], leaves[2])
    assert len(set(leaves)) == 4


def test_no_class_big_enough_is_rejected_naming_the_parameter():
    # five images split into quadrants of 2, 1, 1, 1: none reaches img_min = 4
    xy = [[0, 0], [0, 0.1], [0, 10], [10, 0], [10, 10]]
    with pytest.raises(ValueError, match=r"strategy\.img_min=4 leaves no class"):
        cells(poses(xy, EAST), img_max=4, img_min=4)
