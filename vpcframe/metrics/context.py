"""Checks and shared, memoized quantities of an :class:`~vpcframe.plugins.contracts.EvalContext`.

Several metrics, the per-class table and the evaluation plots need the same derived arrays (the
rank of each test image's ground-truth class, the class medoids). They are computed once per
context and kept in ``ctx.extra`` under the private key :data:`CACHE_KEY`; the arrays of the
context itself are never modified.
"""

from __future__ import annotations

from typing import Any, Callable, TypeVar

import numpy as np

from vpcframe.metrics.medoids import ClassMedoids, class_medoids
from vpcframe.metrics.ranking import clamp_topk, gt_ranks, top_classes
from vpcframe.plugins.contracts import EvalContext

#: Key in ``EvalContext.extra`` of the dict that memoizes derived arrays.
CACHE_KEY = "_vpcframe_metrics_cache"

T = TypeVar("T")


def check_context(ctx: EvalContext) -> None:
    """Raise :class:`ValueError` naming the field if ``ctx`` breaks the contract of EvalContext.

    Checked: ``logits`` is ``(M, C)`` with ``C >= 1`` and finite; ``gt_labels`` is ``(M,)``
    integer in ``[-1, C)``; ``class_sizes`` is ``(C,)`` and equals the count of each label in
    ``train_labels`` (``(N,)`` integer in ``[0, C)``); ``train_xy`` is ``(N, 2)`` finite;
    ``test_xy`` is ``(M, 2)`` and finite at every valid test image.
    """
    cached = _cache(ctx)
    if cached.get("checked"):
        return
    logits = np.asarray(ctx.logits)
    if logits.ndim != 2 or logits.shape[1] < 1:
        raise ValueError(f"EvalContext.logits must be (M, C) with C >= 1, got shape {logits.shape}")
    m, c = logits.shape
    if not np.all(np.isfinite(logits)):
        raise ValueError("EvalContext.logits must be finite (found NaN or inf)")
    gt = _int_array(ctx.gt_labels, "gt_labels", (m,))
    if m and (gt.min() < -1 or gt.max() >= c):
        raise ValueError(
            f"EvalContext.gt_labels must lie in [-1, {c}) (-1 = invalid), "
            f"got range [{gt.min()}, {gt.max()}]"
        )
    sizes = _int_array(ctx.class_sizes, "class_sizes", (c,))
    train_labels = _int_array(ctx.train_labels, "train_labels", None)
    n = len(train_labels)
    if n and (train_labels.min() < 0 or train_labels.max() >= c):
        raise ValueError(
            f"EvalContext.train_labels must lie in [0, {c}), "
            f"got range [{train_labels.min()}, {train_labels.max()}]"
        )
    if not np.array_equal(np.bincount(train_labels, minlength=c), sizes):
        raise ValueError(
            "EvalContext.class_sizes must equal the number of training images of each class "
            "(np.bincount(train_labels, minlength=C))"
        )
    if np.any(sizes[gt[gt >= 0]] == 0):
        raise ValueError(
            "EvalContext.gt_labels: a valid test image's ground-truth class has no training image"
        )
    train_xy = np.asarray(ctx.train_xy)
    if train_xy.shape != (n, 2) or not np.all(np.isfinite(train_xy)):
        raise ValueError(
            f"EvalContext.train_xy must be ({n}, 2) finite metres, got shape {train_xy.shape}"
        )
    test_xy = np.asarray(ctx.test_xy)
    if test_xy.shape != (m, 2):
        raise ValueError(f"EvalContext.test_xy must be ({m}, 2) metres, got shape {test_xy.shape}")
    if not np.all(np.isfinite(test_xy[gt >= 0])):
        raise ValueError("EvalContext.test_xy must be finite at every valid test image")
    cached["checked"] = True


def memoized(ctx: EvalContext, key: str, compute: Callable[[], T]) -> T:
    """``compute()``, evaluated once per context and kept in ``ctx.extra[CACHE_KEY][key]``."""
    cached = _cache(ctx)
    if key not in cached:
        cached[key] = compute()
    return cached[key]


def context_gt_ranks(ctx: EvalContext) -> np.ndarray:
    """``(M,)`` int64 0-based rank of the ground-truth class among each test image's scores,
    ``-1`` for invalid images (see :func:`vpcframe.metrics.ranking.gt_ranks` for ties)."""
    check_context(ctx)
    return memoized(ctx, "gt_ranks", lambda: gt_ranks(ctx.logits, ctx.gt_labels))


def context_top_classes(ctx: EvalContext, k: int) -> np.ndarray:
    """``(M, min(k, C))`` int64 best classes of every test image, best first (ties as in
    :func:`vpcframe.metrics.ranking.top_classes`). The widest table computed so far serves
    every smaller ``k``: the first j columns of the top-k are the top-j."""
    check_context(ctx)
    k = clamp_topk(k, ctx.logits.shape[1])
    cached = _cache(ctx)
    top = cached.get("top_classes")
    if top is None or top.shape[1] < k:
        top = cached["top_classes"] = top_classes(ctx.logits, k)
    return top[:, :k]


def context_medoids(ctx: EvalContext) -> ClassMedoids:
    """The medoid of each class's training positions (see :func:`class_medoids`)."""
    check_context(ctx)
    return memoized(
        ctx,
        "medoids",
        lambda: class_medoids(ctx.train_xy, ctx.train_labels, n_classes=ctx.logits.shape[1]),
    )


def _cache(ctx: EvalContext) -> dict[str, Any]:
    return ctx.extra.setdefault(CACHE_KEY, {})


def _int_array(values: Any, field: str, shape: tuple[int, ...] | None) -> np.ndarray:
    array = np.asarray(values)
    if array.ndim != 1 or (shape is not None and array.shape != shape):
        expected = f"{shape}" if shape is not None else "(N,)"
        raise ValueError(f"EvalContext.{field} must have shape {expected}, got {array.shape}")
    if array.size and not np.issubdtype(array.dtype, np.integer):
        raise ValueError(f"EvalContext.{field} must be integers, got dtype {array.dtype}")
    return array.astype(np.int64, copy=False)
