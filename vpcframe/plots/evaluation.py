"""The evaluation plots of one run, written next to its metrics (logged under ``plots/``).

:func:`write_evaluation_plots` writes, under ``out_dir``:

* ``test_trajectory.png``: the test images on the training trajectory, coloured by whether the
  top-1 class is the ground truth (invalid images grey);
* ``class_gallery.png``: one representative training image per class, for a seeded sample of
  classes (the paper's Fig. D);
* ``top5_examples.png``: a few test images with their top-5 classes' representatives;
* ``localization_error.png``: the distribution of the error between the predicted class's
  medoid and the true position (top-1 and best of top-5).
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from vpcframe.metrics.context import check_context, context_gt_ranks
from vpcframe.metrics.localization import localization_errors
from vpcframe.plots.figure import (
    CORRECT,
    INVALID,
    TRAIN_TRACK,
    WRONG,
    map_axes,
    message,
    new_figure,
    save,
)
from vpcframe.plots.gallery import plot_class_gallery, plot_top5_examples
from vpcframe.plugins.contracts import EvalContext
from vpcframe.types import Session

#: Errors below this are drawn at it on the logarithmic error axis.
_MIN_PLOTTED_ERROR_M = 0.1


def write_evaluation_plots(
    out_dir: Path,
    ctx: EvalContext,
    train: Session,
    test: Session,
    seed: int = 0,
    *,
    gallery_classes: int = 16,
    n_queries: int = 4,
    thresholds_m: Sequence[float] = (5.0, 10.0, 18.0, 25.0),
) -> list[Path]:
    """Write the evaluation PNGs under ``out_dir`` (created) and return their paths.

    Args:
        ctx: the evaluated context; ``train`` / ``test`` are the sessions it was built from
            (their images are shown; ``len(train) == N`` and ``len(test) == M``).
        seed: seeds the sample of classes in the gallery and of test images in the examples.
        gallery_classes: classes shown in the gallery (all when fewer).
        n_queries: test images shown with their top-5 classes.
        thresholds_m: distances marked on the error plot.
    """
    check_context(ctx)
    if len(train) != len(ctx.train_labels) or len(test) != len(ctx.gt_labels):
        raise ValueError(
            f"sessions do not match the context: train has {len(train)} images for "
            f"{len(ctx.train_labels)} labels, test {len(test)} for {len(ctx.gt_labels)}"
        )
    out_dir = Path(out_dir)
    return [
        plot_test_trajectory(out_dir / "test_trajectory.png", ctx, train.name, test.name),
        plot_class_gallery(out_dir / "class_gallery.png", ctx, train, gallery_classes, seed),
        plot_top5_examples(out_dir / "top5_examples.png", ctx, train, test, n_queries, seed),
        plot_localization_errors(out_dir / "localization_error.png", ctx, thresholds_m),
    ]


def plot_test_trajectory(
    path: Path, ctx: EvalContext, train_name: str = "train", test_name: str = "test"
) -> Path:
    """Test positions over the training trajectory: top-1 correct (green), wrong (red),
    invalid (grey crosses)."""
    ranks = context_gt_ranks(ctx)
    valid = ranks >= 0
    correct = ranks == 0
    wrong = valid & ~correct
    n_valid = int(valid.sum())
    fig = new_figure(8.0, 7.0)
    ax = fig.subplots()
    train_xy = np.asarray(ctx.train_xy)
    ax.plot(train_xy[:, 1], train_xy[:, 0], "-", color=TRAIN_TRACK, lw=3, alpha=0.8,
            label=f"training trajectory ({train_name}, {len(train_xy)} img)", zorder=1)
    test_xy = np.asarray(ctx.test_xy)
    share = f", {correct.sum() / n_valid:.1%}" if n_valid else ""
    for mask, colour, marker, label in (
        (~valid, INVALID, "x", f"invalid ({(~valid).sum()})"),
        (wrong, WRONG, "o", f"top-1 wrong ({wrong.sum()})"),
        (correct, CORRECT, "o", f"top-1 correct ({correct.sum()}{share})"),
    ):
        ax.scatter(test_xy[mask, 1], test_xy[mask, 0], s=9, c=colour, marker=marker,
                   linewidths=0.8, label=label, zorder=2)
    map_axes(ax)
    ax.set_title(f"Test session {test_name}: top-1 classification on the map")
    ax.legend(loc="best", fontsize=9, markerscale=2, framealpha=0.9)
    return save(fig, path)


def plot_localization_errors(
    path: Path, ctx: EvalContext, thresholds_m: Sequence[float] = (5.0, 10.0, 18.0, 25.0)
) -> Path:
    """Histogram (left) and cumulative share (right) of the localization error over the valid
    test images, for the top-1 class and the best of the top 5, on a logarithmic metre axis."""
    fig = new_figure(11.0, 4.5)
    left, right = fig.subplots(1, 2)
    top1 = localization_errors(ctx, 1)
    if len(top1) == 0:
        message(left, "no valid test image")
        right.set_axis_off()
        return save(fig, path)
    top5 = localization_errors(ctx, 5)
    shown1 = np.maximum(top1, _MIN_PLOTTED_ERROR_M)
    shown5 = np.maximum(top5, _MIN_PLOTTED_ERROR_M)
    high = max(shown1.max(), max(thresholds_m, default=1.0)) * 1.2
    bins = np.geomspace(_MIN_PLOTTED_ERROR_M, high, 40)
    left.hist(shown1, bins=bins, color=WRONG, alpha=0.55, label="top-1 class")
    left.hist(shown5, bins=bins, histtype="step", color="black", lw=1.5, label="best of top 5")
    left.set_ylabel("test images")
    left.set_title(f"Localization error of {len(top1)} valid test images")
    for errors, colour, name in ((top1, WRONG, "top-1"), (top5, "black", "best of top 5")):
        ordered = np.sort(np.maximum(errors, _MIN_PLOTTED_ERROR_M))
        share = np.arange(1, len(ordered) + 1) / len(ordered)
        right.step(ordered, share, where="post", color=colour,
                   label=f"{name} (median {np.median(errors):.1f} m)")
    lines = ["error ≤   top-1   best of 5"]
    for t in thresholds_m:
        for ax in (left, right):
            ax.axvline(t, color="grey", ls="--", lw=0.8)
        lines.append(f"{t:>5g} m   {np.mean(top1 <= t):>5.1%}   {np.mean(top5 <= t):>7.1%}")
    right.text(0.98, 0.03, "\n".join(lines), transform=right.transAxes, ha="right", va="bottom",
               family="monospace", fontsize=8.5,
               bbox={"facecolor": "white", "edgecolor": "grey", "alpha": 0.9})
    right.set_ylim(0, 1.02)
    right.set_ylabel("share of valid test images with error ≤ x")
    right.set_title("Cumulative share")
    for ax in (left, right):
        ax.set_xscale("log")
        ax.set_xlabel("error: predicted class medoid → true position [m]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=9, loc="upper left")
    floor = f"{_MIN_PLOTTED_ERROR_M:g} m"
    left.text(0.98, 0.98, f"errors < {floor}\ndrawn at {floor}", transform=left.transAxes,
              ha="right", va="top", fontsize=7, color="grey")
    return save(fig, path)
