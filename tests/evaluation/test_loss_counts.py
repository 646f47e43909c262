from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from evaluation_helpers import make_context, random_context

from vpcframe.metrics.counts import ValidCounts, ValidCountsConfig
from vpcframe.metrics.loss import CrossEntropy, CrossEntropyConfig, cross_entropy
from vpcframe.plugins.registry import get_registry


def loss(ctx) -> float:
    return CrossEntropy(CrossEntropyConfig()).compute(ctx)["loss"]


def test_loss_by_hand_natural_log_over_valid_images():
    # Row 0: softmax([0, ln 3]) = [1/4, 3/4], gt 1 -> ln(4/3); row 1: uniform over 2 -> ln 2.
    logits = [[0.0, math.log(3)], [1.0, 1.0], [50.0, -50.0]]
    ctx = make_context(logits, [1, 0, -1], [0, 1])
    assert loss(ctx) == pytest.approx((math.log(4 / 3) + math.log(2)) / 2, rel=1e-6)


def test_loss_matches_torch_and_survives_huge_logits():
    ctx = random_context(seed=5)
    valid = ctx.gt_labels >= 0
    expected = torch.nn.functional.cross_entropy(
        torch.from_numpy(ctx.logits[valid]).double(), torch.from_numpy(ctx.gt_labels[valid])
    ).item()
    assert loss(ctx) == pytest.approx(expected, rel=1e-9)
    big = cross_entropy(np.array([[1000.0, 0.0], [-1000.0, 1000.0]]), np.array([1, 1]))
    np.testing.assert_allclose(big, [1000.0, 0.0])


def test_loss_is_nan_without_valid_images():
    assert math.isnan(loss(make_context([[1.0, 2.0]], [-1], [0, 1])))


def test_counts():
    ctx = make_context([[1, 0]] * 5, [0, -1, 1, -1, -1], [0, 1])
    assert ValidCounts(ValidCountsConfig()).compute(ctx) == {"n_valid": 2.0, "n_invalid": 3.0}


@pytest.mark.parametrize("name, cls", [("loss", CrossEntropy), ("counts", ValidCounts)])
def test_entry_points_resolve_to_these_classes(name, cls):
    assert get_registry(refresh=True).load("metric", name) is cls
