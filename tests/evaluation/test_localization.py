from __future__ import annotations

import math

import numpy as np
import pytest
from evaluation_helpers import make_context, random_context

from vpcframe.metrics.localization import (
    LocalizationConfig,
    LocalizationError,
    localization_errors,
    threshold_key,
)
from vpcframe.metrics.per_class import per_class_table
from vpcframe.plugins.registry import get_registry

# Class 0: training images at x = 0, 3, 4 -> medoid x = 3 (sums 7, 4, 5).
# Class 1: at x = 20, 30 (tie) -> medoid x = 20 (lower index). Class 2: at x = 100.
TRAIN_X = [0, 3, 4, 20, 30, 100]
TRAIN_LABELS = [0, 0, 0, 1, 1, 2]
# test 0: predicts 0 (medoid 3), true x = 7 -> error 4; 2nd best class 1 (medoid 20) -> 13
# test 1: predicts 2 (medoid 100), true x = 22 -> error 78; best of top-2: class 1 -> 2
# test 2: predicts 1 (medoid 20), true x = 20, y = 12 -> error 12
# test 3: invalid (true position far away) -> left out
LOGITS = [[5, 4, 0], [0, 4, 5], [0, 5, 1], [5, 0, 0]]
GT = [0, 1, 1, -1]
TEST_XY = [[7, 0], [22, 0], [20, 12], [5000, 0]]


def _ctx():
    return make_context(
        LOGITS, GT, TRAIN_LABELS, np.c_[TRAIN_X, np.zeros(6)], np.asarray(TEST_XY, dtype=float)
    )


def test_localization_by_hand():
    ctx = _ctx()
    np.testing.assert_allclose(localization_errors(ctx), [4, 78, 12])
    np.testing.assert_allclose(localization_errors(ctx, best_of=2), [4, 2, 12])
    got = LocalizationError(LocalizationConfig(thresholds_m=[5, 12, 18], best_of=2)).compute(ctx)
    assert got == {
        "loc_median_m": 12.0,
        "loc_within_5m": 1 / 3,
        "loc_within_12m": 2 / 3,  # "within" includes the threshold
        "loc_within_18m": 2 / 3,
        "loc_top2_median_m": 4.0,
        "loc_top2_within_5m": 2 / 3,
        "loc_top2_within_12m": 1.0,
        "loc_top2_within_18m": 1.0,
    }


def test_default_keys_match_the_spec():
    got = LocalizationError(LocalizationConfig()).compute(_ctx())
    expected = {"loc_median_m"} | {f"loc_within_{t}m" for t in (5, 10, 18, 25)}
    expected |= {"loc_top5_median_m"} | {f"loc_top5_within_{t}m" for t in (5, 10, 18, 25)}
    assert set(got) == expected
    # K = 3 < 5: the best of the top 5 is the best over all three classes.
    assert got["loc_top5_median_m"] == pytest.approx(4.0)


def test_only_valid_images_count_and_empty_v_gives_nan():
    ctx = _ctx()
    moved = np.asarray(TEST_XY, dtype=float)
    moved[3] = [3, 0]  # the invalid image now sits on a medoid: nothing may change
    ctx2 = make_context(LOGITS, GT, TRAIN_LABELS, np.c_[TRAIN_X, np.zeros(6)], moved)
    metric = LocalizationError(LocalizationConfig())
    assert metric.compute(ctx) == metric.compute(ctx2)
    none_valid = make_context(LOGITS, [-1] * 4, TRAIN_LABELS, np.c_[TRAIN_X, np.zeros(6)], moved)
    assert all(math.isnan(v) for v in metric.compute(none_valid).values())


def test_threshold_key_format():
    assert [threshold_key(t) for t in (5, 18.0, 2.5, 0.25)] == ["5", "18", "2.5", "0.25"]


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"thresholds_m": []}, "thresholds_m"),
        ({"thresholds_m": [5, -1]}, "thresholds_m"),
        ({"thresholds_m": [5, 5.0]}, "thresholds_m"),
        ({"thresholds_m": [float("inf")]}, "thresholds_m"),
        ({"best_of": 0}, "best_of"),
        ({"best_of": 2.0}, "best_of"),
    ],
)
def test_bad_config_is_rejected(kwargs, match):
    with pytest.raises(ValueError, match=rf"metrics\.localization\.{match} must be"):
        LocalizationConfig(**kwargs)


def test_per_class_table_by_hand():
    table = per_class_table(_ctx())
    assert list(table.columns) == [
        "label", "size", "n_test", "sr_top1", "sr_top5", "medoid_x", "medoid_y"
    ]
    assert table["label"].tolist() == [0, 1, 2]
    assert table["size"].tolist() == [3, 2, 1]
    assert table["n_test"].tolist() == [1, 2, 0]
    assert table["sr_top1"].tolist()[:2] == [1.0, 0.5]
    assert table["sr_top5"].tolist()[:2] == [1.0, 1.0]
    assert table[["sr_top1", "sr_top5"]].iloc[2].isna().all()
    assert table["medoid_x"].tolist() == [3, 20, 100]


def test_per_class_table_agrees_with_global_sr():
    ctx = random_context(seed=2)
    table = per_class_table(ctx)
    assert table["n_test"].sum() == np.count_nonzero(ctx.gt_labels >= 0)
    assert table["size"].sum() == len(ctx.train_labels)
    weighted = (table["sr_top1"].fillna(0) * table["n_test"]).sum() / table["n_test"].sum()
    top1 = np.argmax(ctx.logits, axis=1)
    valid = ctx.gt_labels >= 0
    assert weighted == pytest.approx(np.mean(top1[valid] == ctx.gt_labels[valid]))


def test_entry_point_resolves_to_this_class():
    assert get_registry(refresh=True).load("metric", "localization") is LocalizationError
