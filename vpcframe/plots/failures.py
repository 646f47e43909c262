"""The failure gallery (``plots/failure_gallery.png``): the worst-localized valid test images
(top-1 error, as ``test/loc_median_m``; ties in test order) beside the medoid images of their
true and predicted classes."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vpcframe.metrics.context import context_medoids
from vpcframe.metrics.localization import localization_errors
from vpcframe.plots.figure import CORRECT, INVALID, WRONG, message, new_figure, save
from vpcframe.plots.gallery import _tile, _tile_grid
from vpcframe.plugins.contracts import EvalContext
from vpcframe.types import Session


def worst_localized(ctx: EvalContext, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``n`` valid test images with the largest top-1 localization error, worst first:
    ``(indices into the test session, errors in metres)``."""
    valid = np.flatnonzero(ctx.valid)
    errors = localization_errors(ctx, best_of=1)
    order = np.argsort(-errors, kind="stable")[:n]
    return valid[order], errors[order]


def plot_failure_gallery(path: Path, ctx: EvalContext, train: Session, test: Session,
                         n_queries: int = 8) -> Path:
    """One row per worst-localized valid test image (:func:`worst_localized`): the test image,
    the medoid image of its true class (grey frame) and of its predicted class (green when it
    is the true class, red otherwise), titled with the error in metres."""
    if n_queries < 1:
        raise ValueError(f"n_queries must be >= 1, got {n_queries}")
    queries, errors = worst_localized(ctx, n_queries)
    if len(queries) == 0:
        fig = new_figure(6.0, 2.0)
        message(fig.subplots(), "no valid test image")
        return save(fig, path)
    fig, axes = _tile_grid(len(queries), 3, f"The {len(queries)} worst-localized test images")
    medoid = context_medoids(ctx).index
    predicted = np.asarray(ctx.logits)[queries].argmax(axis=1)
    for row, (n, err, pred) in enumerate(zip(queries, errors, predicted)):
        gt = int(ctx.gt_labels[n])
        _tile(axes[row, 0], test.images[n], f"test #{n}: {err:.1f} m off")
        _tile(axes[row, 1], train.images[medoid[gt]], f"truth: class {gt}", frame=INVALID)
        _tile(axes[row, 2], train.images[medoid[pred]], f"predicted: class {pred}",
              frame=CORRECT if pred == gt else WRONG)
    return save(fig, path)
