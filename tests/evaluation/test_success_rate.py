from __future__ import annotations

import math

import numpy as np
import pytest
from evaluation_helpers import make_context, random_context

from vpcframe.metrics.success_rate import (
    NormalizedSuccessRate,
    NormalizedSuccessRateConfig,
    SuccessRate,
    SuccessRateConfig,
)
from vpcframe.plugins.registry import get_registry


def sr(ctx, topk=(1, 5)):
    return SuccessRate(SuccessRateConfig(topk=list(topk))).compute(ctx)


def nsr(ctx, topk=(1, 5)):
    return NormalizedSuccessRate(NormalizedSuccessRateConfig(topk=list(topk))).compute(ctx)


# Six classes; class 0 has 4 training images, class 1 has 2, the rest 1 each.
TRAIN_LABELS = [0, 0, 0, 0, 1, 1, 2, 3, 4, 5]
LOGITS = [
    [9, 1, 0, 0, 0, 0],  # gt 0: rank 0
    [9, 8, 0, 0, 0, 0],  # gt 1: rank 1
    [0, 1, 2, 3, 4, 5],  # gt 0: rank 5
    [0, 0, 0, 0, 0, 9],  # invalid
]


def test_sr_and_nsr_by_hand_with_unequal_class_sizes():
    ctx = make_context(LOGITS, [0, 1, 0, -1], TRAIN_LABELS)
    assert sr(ctx, [1, 2, 5]) == {"sr_top1": 1 / 3, "sr_top2": 2 / 3, "sr_top5": 2 / 3}
    # NSR@1: only image 0 (class of 4) -> (1/4) / 3; NSR@2 adds image 1 (class of 2).
    got = nsr(ctx, [1, 2, 6])
    assert got["nsr_top1"] == pytest.approx((1 / 4) / 3)
    assert got["nsr_top2"] == pytest.approx((1 / 4 + 1 / 2) / 3)
    assert got["nsr_top6"] == pytest.approx((1 / 4 + 1 / 2 + 1 / 4) / 3)


def test_invalid_images_are_left_out():
    base = make_context(LOGITS, [0, 1, 0, -1], TRAIN_LABELS)
    changed_logits = np.array(LOGITS, dtype=np.float32)
    changed_logits[3] = [9, 0, 0, 0, 0, 0]  # the invalid image's scores change
    changed = make_context(changed_logits, [0, 1, 0, -1], TRAIN_LABELS)
    assert sr(base) == sr(changed)
    assert nsr(base) == nsr(changed)
    # Dropping the invalid row entirely gives the same values too.
    dropped = make_context(LOGITS[:3], [0, 1, 0], TRAIN_LABELS)
    assert sr(dropped) == sr(base)


def test_ties_go_to_the_lower_class_index():
    logits = [[5, 5, 0], [5, 5, 0]]
    ctx = make_context(logits, [0, 1], [0, 1, 2])
    assert sr(ctx, [1, 2]) == {"sr_top1": 0.5, "sr_top2": 1.0}


def test_topk_larger_than_number_of_classes_is_clamped():
    rng = np.random.default_rng(1)
    logits = rng.normal(size=(7, 3))
    ctx = make_context(logits, rng.integers(0, 3, 7), [0, 1, 1, 2])
    got = sr(ctx, [1, 3, 5])
    assert got["sr_top5"] == got["sr_top3"] == 1.0
    assert got["sr_top1"] == pytest.approx(np.mean(np.argmax(logits, 1) == ctx.gt_labels))


def test_no_valid_image_gives_nan():
    ctx = make_context([[1, 0], [0, 1]], [-1, -1], [0, 1])
    assert all(math.isnan(v) for v in sr(ctx).values())
    assert all(math.isnan(v) for v in nsr(ctx).values())


def test_sr_matches_a_direct_count_on_random_data():
    ctx = random_context(seed=3)
    valid = ctx.gt_labels >= 0
    order = np.argsort(-ctx.logits, axis=1, kind="stable")
    hits5 = [g in row[:5] for g, row in zip(ctx.gt_labels[valid], order[valid])]
    assert sr(ctx)["sr_top5"] == pytest.approx(np.mean(hits5))
    weights = 1 / ctx.class_sizes[ctx.gt_labels[valid]]
    assert nsr(ctx)["nsr_top5"] == pytest.approx(np.mean(np.array(hits5) * weights))


@pytest.mark.parametrize("topk", [[], [0], [1, 1], ["5"], [True], [2.5]])
@pytest.mark.parametrize("config_class", [SuccessRateConfig, NormalizedSuccessRateConfig])
def test_bad_topk_is_rejected_naming_the_parameter(config_class, topk):
    with pytest.raises(ValueError, match=r"metrics\.n?sr\.topk must be"):
        config_class(topk=topk)


def test_inconsistent_context_is_rejected():
    ctx = make_context(LOGITS, [0, 1, 0, 7], TRAIN_LABELS)
    with pytest.raises(ValueError, match="gt_labels must lie in"):
        sr(ctx)
    bad_sizes = make_context(LOGITS, [0, 1, 0, -1], TRAIN_LABELS)
    object.__setattr__(bad_sizes, "class_sizes", np.ones(6, dtype=np.int64))
    with pytest.raises(ValueError, match="class_sizes must equal"):
        nsr(bad_sizes)
    nan_logits = np.array(LOGITS, dtype=np.float32)
    nan_logits[0, 0] = np.nan
    with pytest.raises(ValueError, match="logits must be finite"):
        sr(make_context(nan_logits, [0, 1, 0, -1], TRAIN_LABELS))


@pytest.mark.parametrize(
    "name, cls", [("sr", SuccessRate), ("nsr", NormalizedSuccessRate)]
)
def test_entry_points_resolve_to_these_classes(name, cls):
    assert get_registry(refresh=True).load("metric", name) is cls
