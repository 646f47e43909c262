"""The class table, the top-k table, batch resizing and the failure gallery, on small inputs."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from vpcframe.plugins.contracts import EvalContext
from vpcframe.serving.classes import CLASS_COLUMNS, class_table
from vpcframe.serving.pyfunc import resize_batch
from vpcframe.serving.topk import top_class_matrix, topk_frame
from vpcframe.types import Poses


def poses(xy, yaw_deg) -> Poses:
    return Poses(np.arange(len(xy), dtype=np.int64) * 1000, np.asarray(xy, float),
                 np.radians(np.asarray(yaw_deg, float)))


def test_class_table_counts_centroids_circular_heading_and_medoids():
    p = poses([[0, 0], [1, 0], [10, 0], [5, 5], [5, 6], [5, 7]], [170, -170, 0, 90, 90, 90])
    labels = np.array([0, 0, 0, 2, 2, 2])
    table = class_table(p, labels, 4)
    assert tuple(table.columns) == CLASS_COLUMNS
    assert table["n_images"].tolist() == [3, 0, 3, 0]
    assert table.loc[0, "centroid_x"] == pytest.approx(11 / 3)
    assert table.loc[0, "medoid_index"] == 1 and table.loc[0, "medoid_utime"] == 1000
    assert table.loc[2, ["medoid_x", "medoid_y"]].tolist() == [5.0, 6.0]
    # 170° and -170° average to 180°, not 0° (the third image at 0° pulls it a little)
    assert abs(table.loc[0, "heading_deg"]) > 170
    assert table.loc[1, ["medoid_index", "medoid_utime"]].tolist() == [-1, -1]
    assert np.isnan(table.loc[1, "centroid_x"]) and np.isnan(table.loc[1, "heading_deg"])


def test_topk_frame_ranks_ties_by_class_index_and_gives_medoid_positions():
    classes = pd.DataFrame({"medoid_x": [0.0, 1.0, 2.0], "medoid_y": [0.0, 10.0, 20.0]})
    logits = np.array([[1.0, 3.0, 3.0], [0.0, 0.0, 0.0]], np.float32)
    table = topk_frame(logits, classes, 5)  # clamped to the 3 classes
    assert top_class_matrix(table).tolist() == [[1, 2, 0], [0, 1, 2]]
    assert table["score_1"].iloc[1] == pytest.approx(1 / 3)
    assert table[["x", "y"]].iloc[0].tolist() == [1.0, 10.0]
    assert table[["x_2", "y_2"]].iloc[0].tolist() == [2.0, 20.0]
    with pytest.raises(ValueError, match=r"logits must be \(M, 3\)"):
        topk_frame(np.zeros((1, 4)), classes, 1)


def test_resize_batch_resizes_other_sizes_and_rejects_non_uint8_rgb():
    images = [np.zeros((8, 8, 3), np.uint8), np.full((16, 12, 3), 200, np.uint8)]
    out = resize_batch(images, 8)
    assert out.shape == (2, 8, 8, 3) and out.dtype == np.uint8 and (out[1] == 200).all()
    assert resize_batch(np.zeros((8, 8, 3), np.uint8), 8).shape == (1, 8, 8, 3)
    with pytest.raises(ValueError, match=r"image 0: expected an \(H, W, 3\) uint8 RGB array"):
        resize_batch(np.zeros((1, 8, 8, 3), np.float32), 8)


def test_failure_gallery_picks_the_worst_localized_valid_images(tmp_path):
    from vpcframe.plots.failures import plot_failure_gallery, worst_localized
    from vpcframe.types import Session

    train_xy = np.array([[0.0, 0.0], [100.0, 0.0]])
    ctx = EvalContext(logits=np.array([[0, 1], [1, 0], [0, 1], [1, 0]], np.float32),
                      gt_labels=np.array([0, 0, -1, 1]), class_sizes=np.array([1, 1]),
                      train_xy=train_xy, train_labels=np.array([0, 1]),
                      test_xy=np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 0.0], [90.0, 0.0]]))
    index, errors = worst_localized(ctx, 2)
    # predicted: class 1 (at x=100), 0, -, 0; the invalid image 2 is left out
    assert index.tolist() == [0, 3] and errors.tolist() == [100.0, 90.0]
    images = np.zeros((4, 8, 8, 3), np.uint8)
    train = Session("train", poses(train_xy, [0, 0]), images[:2], "t")
    test = Session("test", poses(ctx.test_xy, [0] * 4), images, "s")
    png = plot_failure_gallery(tmp_path / "f.png", ctx, train, test, n_queries=3)
    assert png.stat().st_size > 0
