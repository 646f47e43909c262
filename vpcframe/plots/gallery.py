"""Image galleries of place classes (the paper's Fig. D): one representative training image per
class, and the representatives of a few test images' top-5 predicted classes.

A class's representative is the training image at its medoid (the training position nearest
the medoid is the medoid itself, see :mod:`vpcframe.metrics.medoids`).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from vpcframe.metrics.context import context_medoids, context_top_classes
from vpcframe.plots.figure import CORRECT, INVALID, WRONG, message, new_figure, save
from vpcframe.plugins.contracts import EvalContext
from vpcframe.types import Session

#: Side of one image tile, in inches.
_TILE_IN = 1.55
#: Narrowest figure, so that titles fit.
_MIN_WIDTH_IN = 6.0
#: Height of the band above the tiles (figure title and the first row's tile titles), inches.
_TITLE_IN = 0.75


def plot_class_gallery(
    path: Path, ctx: EvalContext, train: Session, n_classes: int = 16, seed: int = 0
) -> Path:
    """A grid of the representatives of ``n_classes`` classes drawn at random (seeded, without
    replacement; all classes when there are fewer), in label order, each titled with its label
    and size."""
    if n_classes < 1:
        raise ValueError(f"n_classes must be >= 1, got {n_classes}")
    medoids = context_medoids(ctx)
    present = np.flatnonzero(medoids.index >= 0)
    rng = np.random.default_rng(seed)
    chosen = np.sort(rng.choice(present, size=min(n_classes, len(present)), replace=False))
    cols = _grid_columns(len(chosen))
    rows = max(1, math.ceil(len(chosen) / cols))
    fig, axes = _tile_grid(
        rows, cols, f"{len(chosen)} of {len(present)} classes: the training image at each "
        f"class medoid",
    )
    axes = axes.ravel()
    for ax, label in zip(axes, chosen):
        title = f"class {label}\n{ctx.class_sizes[label]} img"
        _tile(ax, train.images[medoids.index[label]], title)
    for ax in axes[len(chosen) :]:
        ax.set_axis_off()
    return save(fig, path)


def plot_top5_examples(
    path: Path, ctx: EvalContext, train: Session, test: Session, n_queries: int = 4, seed: int = 0
) -> Path:
    """For ``n_queries`` valid test images drawn at random (seeded): the test image, the
    representatives of its 5 best classes (green frame: the ground-truth class, red: another)
    and the representative of its ground-truth class (grey frame)."""
    if n_queries < 1:
        raise ValueError(f"n_queries must be >= 1, got {n_queries}")
    valid = np.flatnonzero(ctx.valid)
    k = min(5, ctx.logits.shape[1])
    cols = k + 2
    rng = np.random.default_rng(seed)
    queries = np.sort(rng.choice(valid, size=min(n_queries, len(valid)), replace=False))
    if len(queries) == 0:
        fig = new_figure(_MIN_WIDTH_IN, 2.0)
        message(fig.subplots(), "no valid test image")
        return save(fig, path)
    fig, axes = _tile_grid(
        len(queries), cols,
        f"Test images and their top-{k} predicted classes (green: the ground-truth class)",
    )
    medoid_index = context_medoids(ctx).index
    best = context_top_classes(ctx, k)[queries]
    for row, (n, predicted) in enumerate(zip(queries, best)):
        gt = int(ctx.gt_labels[n])
        _tile(axes[row, 0], test.images[n], f"test #{n}")
        for col, label in enumerate(predicted, start=1):
            colour = CORRECT if label == gt else WRONG
            _tile(axes[row, col], train.images[medoid_index[label]], f"{col}: class {label}",
                  frame=colour)
        _tile(axes[row, -1], train.images[medoid_index[gt]], f"truth: class {gt}", frame=INVALID)
    return save(fig, path)


def _tile_grid(rows: int, cols: int, title: str) -> tuple[Figure, np.ndarray]:
    """A titled figure with a ``(rows, cols)`` array of tile axes, placed by hand (fast)."""
    width = max(cols * _TILE_IN, _MIN_WIDTH_IN)
    height = rows * _TILE_IN * 1.18 + _TITLE_IN
    fig = new_figure(width, height, layout=None)
    fig.suptitle(title, fontsize=11, y=1 - 0.08 / height, va="top")
    axes = fig.subplots(rows, cols, squeeze=False)
    fig.subplots_adjust(left=0.01, right=0.99, bottom=0.01, top=1 - _TITLE_IN / height,
                        wspace=0.08, hspace=0.3)
    return fig, axes


def _grid_columns(n: int) -> int:
    """Columns of a grid for ``n`` tiles: at least as wide as tall, fewest empty cells."""
    if n <= 1:
        return 1
    candidates = range(math.ceil(math.sqrt(n)), math.ceil(math.sqrt(2 * n)) + 1)
    return min(candidates, key=lambda cols: (-n % cols, cols))


def _tile(ax: Axes, image: np.ndarray, title: str, frame: str | None = None) -> None:
    ax.imshow(np.asarray(image), interpolation="nearest")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title, fontsize=8)
    for spine in ax.spines.values():
        spine.set_visible(frame is not None)
        if frame is not None:
            spine.set_edgecolor(frame)
            spine.set_linewidth(4)
