from __future__ import annotations

import pytest
from evaluation_helpers import make_context, random_context, sessions_for
from report_checks import assert_real_png

from vpcframe.plots.evaluation import write_evaluation_plots
from vpcframe.plots.gallery import plot_class_gallery


def test_writes_readable_pngs(tmp_path):
    ctx = random_context(seed=0, n_train=200, n_test=60, n_classes=10)
    train, test = sessions_for(ctx)
    paths = write_evaluation_plots(tmp_path / "plots", ctx, train, test, seed=0)
    assert [p.name for p in paths] == [
        "test_trajectory.png", "class_gallery.png", "top5_examples.png", "localization_error.png"
    ]
    for path in paths:
        assert path.parent == tmp_path / "plots"
        assert_real_png(path)


def test_gallery_is_deterministic_for_a_seed(tmp_path):
    ctx = random_context(seed=1, n_train=200, n_test=40, n_classes=20)
    train, _ = sessions_for(ctx)
    a = plot_class_gallery(tmp_path / "a.png", ctx, train, n_classes=6, seed=3).read_bytes()
    b = plot_class_gallery(tmp_path / "b.png", ctx, train, n_classes=6, seed=3).read_bytes()
    c = plot_class_gallery(tmp_path / "c.png", ctx, train, n_classes=6, seed=4).read_bytes()
    assert a == b
    assert a != c


def test_no_valid_test_image_and_few_classes_still_plot(tmp_path):
    ctx = make_context([[1.0, 0.0]] * 3, [-1, -1, -1], [0, 1, 1],
                       train_xy=[[0, 0], [10, 0], [12, 0]], test_xy=[[0, 1], [5, 5], [9, 9]])
    train, test = sessions_for(ctx)
    for path in write_evaluation_plots(tmp_path, ctx, train, test):
        assert_real_png(path, min_side=150)


def test_sessions_must_match_the_context(tmp_path):
    ctx = random_context(seed=0, n_train=50, n_test=10, n_classes=4)
    other = random_context(seed=0, n_train=60, n_test=10, n_classes=4)
    train, test = sessions_for(other)
    with pytest.raises(ValueError, match="sessions do not match the context"):
        write_evaluation_plots(tmp_path, ctx, train, test)
    assert not any(tmp_path.iterdir())
