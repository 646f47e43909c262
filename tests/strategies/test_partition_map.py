"""The partition map PNG: written, coloured by class, east to the right."""

from __future__ import annotations

import numpy as np
from matplotlib.image import imread
from strategy_helpers import EAST, poses

from vpcframe.plots.partition_map import class_colors, plot_partition_map


def test_consecutive_classes_get_clearly_different_colours():
    colors = class_colors(1000)
    assert colors.shape == (1000, 3) and colors.min() >= 0 and colors.max() <= 1
    step = np.linalg.norm(np.diff(colors, axis=0), axis=1)
    assert step.min() > 0.15
    # no colour repeats among the first 200 classes
    assert len({tuple(np.round(c, 3)) for c in colors[:200]}) == 200


def _coloured_pixels(png, rgb, tol=0.06):
    img = imread(png)[..., :3]
    return np.argwhere(np.all(np.abs(img - rgb) < tol, axis=-1))


def test_map_is_a_png_with_each_class_colour_and_east_horizontal(tmp_path):
    # a street running east (y from 0 to 300 m at x = 0), three classes along it
    y = np.linspace(0, 300, 300)
    p = poses(np.column_stack([np.zeros_like(y), y]), EAST)
    labels = np.repeat([0, 1, 2], 100)
    out = plot_partition_map(p, labels, tmp_path / "plots" / "map.png", title="three")
    assert out == tmp_path / "plots" / "map.png" and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    colors = class_colors(3)
    columns = []
    for c in range(3):
        pixels = _coloured_pixels(out, colors[c])
        assert len(pixels) > 20, f"class {c} colour not drawn"
        assert np.ptp(pixels[:, 1]) > 5 * max(np.ptp(pixels[:, 0]), 1)  # a horizontal stroke
        columns.append(np.median(pixels[:, 1]))
    assert columns[0] < columns[1] < columns[2]  # y grows to the right


def test_north_is_up(tmp_path):
    x = np.linspace(0, 300, 300)
    p = poses(np.column_stack([x, np.zeros_like(x)]))
    out = plot_partition_map(p, np.repeat([0, 1], 150), tmp_path / "north.png")
    rows = [np.median(_coloured_pixels(out, class_colors(2)[c])[:, 0]) for c in range(2)]
    assert rows[1] < rows[0]  # the northern class is higher in the image (smaller row index)


def test_many_classes_and_an_empty_session(tmp_path):
    rng = np.random.default_rng(0)
    xy = np.cumsum(rng.normal(size=(5000, 2)), axis=0)
    labels = np.arange(5000) // 10
    assert plot_partition_map(poses(xy), labels, tmp_path / "many.png").stat().st_size > 1000
    empty = poses(np.zeros((0, 2)))
    assert plot_partition_map(empty, np.zeros(0, dtype=np.int64), tmp_path / "empty.png").exists()
