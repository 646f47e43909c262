"""The example plugins keep the vpcframe plugin contracts (vpcframe.testing), are registered
through their entry points, and reject bad parameters with messages naming them."""

from __future__ import annotations

import numpy as np
import pytest
from vpcframe_example.extractor import GrayTilesExtractor
from vpcframe_example.metric import RankMetric
from vpcframe_example.strategy import CourseSectorsStrategy

from vpcframe.api import PLUGIN_API_VERSION, EvalContext
from vpcframe.testing import (
    check_entry_point,
    check_extractor,
    check_metric,
    check_strategy,
    create_plugin,
    make_eval_context,
    make_poses,
)


@pytest.mark.parametrize("params", [{"K": 5, "n_headings": 2}, {"K": 1, "n_headings": 1},
                                    {"K": 12, "n_headings": 8}])
def test_course_sectors_keeps_the_strategy_contract(params):
    assert check_strategy(CourseSectorsStrategy, "course_sectors", seeds=(0,), n_images=48, **params) > 0


def test_course_sectors_splits_a_reversal_by_heading():
    poses = make_poses(40, "reversal")
    one = create_plugin("strategy", "course_sectors", K=1, n_headings=1)
    two = create_plugin("strategy", "course_sectors", K=1, n_headings=2)
    assert np.array_equal(one.partition(poses, None, 0), np.zeros(40))
    # One interval; out (heading 0°) and back (180°) fall in opposite sectors.
    assert np.array_equal(two.partition(poses, None, 0), np.repeat([0, 1], 20))


def test_rank_metric_keeps_the_metric_contract():
    values = check_metric(RankMetric, "rank", within=2)
    assert set(values) == {"rank_median", "rank_within_2"}
    assert 0.0 <= values["rank_within_2"] <= 1.0 and values["rank_median"] >= 1


def test_rank_metric_values_by_hand():
    ctx = make_eval_context(n_classes=3)
    logits = np.array([[3, 2, 1], [1, 3, 2], [1, 2, 3], [3, 2, 1]], np.float32)
    gt = np.array([0, 2, 0, -1])
    small = EvalContext(logits, gt, ctx.class_sizes, ctx.train_xy, ctx.train_labels, ctx.test_xy[:4])
    metric = create_plugin("metric", "rank", within=2)
    assert metric.compute(small) == {"rank_median": 2.0, "rank_within_2": pytest.approx(2 / 3)}


def test_gray_tiles_keeps_the_extractor_contract():
    assert check_extractor(GrayTilesExtractor, "gray_tiles", image_size=16, tiles=4) == 16


def test_entry_points_and_api_version():
    for kind, name, cls in (("strategy", "course_sectors", CourseSectorsStrategy),
                            ("metric", "rank", RankMetric), ("extractor", "gray_tiles", GrayTilesExtractor)):
        assert check_entry_point(kind, name) is cls
        assert cls.plugin_api_version == PLUGIN_API_VERSION


def test_bad_parameters_name_the_key():
    with pytest.raises(ValueError, match=r"strategy.n_headings must be an integer in \[1, 36\], got 0"):
        create_plugin("strategy", "course_sectors", n_headings=0)
    with pytest.raises(ValueError, match=r"extractor.image_size=30 must be a multiple of extractor.tiles=8"):
        create_plugin("extractor", "gray_tiles", image_size=30)
    with pytest.raises(ValueError, match=r"did you mean 'n_headings'"):
        create_plugin("strategy", "course_sectors", n_heading=2)
