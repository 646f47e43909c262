"""``grid_heading``: revisits share classes, opposite directions do not; small-class modes."""

from __future__ import annotations

import numpy as np
import pytest
from strategy_helpers import EAST, WEST, join, poses, street_pass

from vpcframe.strategies.grid_heading import GridHeadingConfig, GridHeadingStrategy, grid_cells
from vpcframe.strategies.headings import heading_bins


def grid(poses_, **kwargs):
    return GridHeadingStrategy(GridHeadingConfig(**kwargs)).partition(poses_, None, 0)


@pytest.fixture
def three_passes():
    """East along x=5 (y 0..99), a detour far north, east again at x=6, then west at x=5."""
    east1 = street_pass(0.5, 99.5, x=5.0)
    detour = street_pass(0.5, 99.5, x=505.0)
    east2 = street_pass(0.0, 99.0, x=6.0)
    west = street_pass(99.5, 0.5, x=5.0)
    return join(east1, detour, east2, west), [len(p[0]) for p in (east1, detour, east2, west)]


def test_revisits_in_the_same_direction_share_a_class_and_opposite_ones_do_not(three_passes):
    p, sizes = three_passes
    labels = grid(p, M=10.0, alpha=30.0, min_images=1)
    e1, _, e2, w = np.split(labels, np.cumsum(sizes)[:-1])
    y = p.xy[:, 1]
    y1, _, y2, yw = np.split(y, np.cumsum(sizes)[:-1])
    for label, yy in zip(e2, y2):  # each image of pass 2 is in the class of pass 1 at its cell
        assert set(e1[np.floor(y1 / 10) == np.floor(yy / 10)]) == {label}
    assert not set(w) & set(e1)
    # 10 cells per street: east, north detour, west -> 30 classes
    assert labels.max() + 1 == 30


def test_classes_are_exactly_cells_times_heading_sectors():
    rng = np.random.default_rng(1)
    xy = rng.uniform(-50, 50, (400, 2))
    yaw = rng.uniform(-np.pi, np.pi, 400)
    labels = grid(poses(xy, yaw), M=20.0, alpha=90.0, min_images=1)
    cells = grid_cells(xy, 20.0)
    bins = heading_bins(yaw, 90.0)
    keys = {(a, b, c) for a, b, c in zip(cells[:, 0], cells[:, 1], bins)}
    assert labels.max() + 1 == len(keys)
    for (a, b, c) in keys:  # each (cell, sector) is one whole class
        members = (cells[:, 0] == a) & (cells[:, 1] == b) & (bins == c)
        assert len(set(labels[members])) == 1


def test_grid_is_anchored_at_the_origin_not_at_the_data():
    a = grid(poses([[1, 1], [9, 9], [11, 1]]), M=10.0, alpha=360.0, min_images=1)
    b = grid(poses([[1, 1], [9, 9], [11, 1], [-3, -3]]), M=10.0, alpha=360.0, min_images=1)
    assert a.tolist() == [0, 0, 1] and b[:3].tolist() == [0, 0, 1]


def test_heading_sectors_start_at_zero_and_wrap():
    deg = np.array([0.0, 29.9, 30.0, 359.9, -0.1, 360.0, 720.0 + 45.0])
    assert heading_bins(np.radians(deg), 30.0).tolist() == [0, 0, 1, 11, 11, 0, 1]
    # 100 does not divide 360: sectors [0,100) [100,200) [200,300) [300,360)
    assert heading_bins(np.radians([299.0, 300.0, 359.0]), 100.0).tolist() == [2, 3, 3]


def test_merge_moves_a_small_class_whole_and_drop_image_by_image():
    # one street (heading ignored), M = 10: A = cell 0 (y 1..5), S = cell 1 (y 10.5, 19.5),
    # B = cell 2 (y 21..25). min_images = 3 makes S small. S's centroid (15) is nearer B's (23)
    # than A's (3); its image at 10.5 is nearer A's image at 5, the one at 19.5 nearer B's at 21.
    y = [1, 2, 3, 4, 5, 10.5, 19.5, 21, 22, 23, 24, 25]
    p = poses(np.column_stack([np.zeros(12), y]), EAST)
    kw = dict(M=10.0, alpha=360.0, min_images=3)
    assert grid(p, small_classes="merge", **kw).tolist() == [0] * 5 + [1, 1] + [1] * 5
    assert grid(p, small_classes="drop", **kw).tolist() == [0] * 5 + [0, 1] + [1] * 5


def test_a_small_class_prefers_a_nearby_class_facing_its_way_over_the_opposite_direction():
    # S: two images heading east at y = 15; W: heading west right there; E: east 10 m further
    east = ([[0, 15], [0, 15.5]], EAST)
    west = ([[0, 11], [0, 12], [0, 13], [0, 14]], WEST)
    east_far = ([[0, 25], [0, 26], [0, 27], [0, 28]], EAST)
    xy = np.concatenate([np.array(east[0]), np.array(west[0]), np.array(east_far[0])], dtype=float)
    yaw = np.r_[np.full(2, EAST), np.full(4, WEST), np.full(4, EAST)]
    for mode in ("merge", "drop"):
        labels = grid(poses(xy, yaw), M=10.0, alpha=30.0, min_images=3, small_classes=mode)
        assert labels[0] == labels[1] == labels[-1] != labels[2], mode


def test_no_class_big_enough_is_rejected_naming_the_parameter():
    with pytest.raises(ValueError, match=r"strategy\.min_images=5 leaves no class"):
        grid(poses([[0, 0], [100, 100]]), min_images=5)
