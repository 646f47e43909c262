"""Ranking classes by classifier score, with one tie rule used everywhere.

Tie rule: classes are ordered by decreasing score, and classes with *equal* scores by increasing
class index, i.e. exactly the order of ``np.argsort(-scores, kind="stable")``. A test image's
ground-truth class is in its top-X when its rank under that order is below X. With all scores
equal, the top-1 class is therefore class 0.

Work is done in blocks of rows so that memory stays bounded by about
``block_elements`` × 8 bytes whatever ``M`` is.
"""

from __future__ import annotations

import numpy as np

#: Scores processed at once (rows × classes) by the blocked functions below.
DEFAULT_BLOCK_ELEMENTS = 1 << 22


def clamp_topk(k: int, n_classes: int) -> int:
    """Top-X with X larger than the number of classes C means top-C."""
    return min(int(k), int(n_classes))


def gt_ranks(
    logits: np.ndarray, gt_labels: np.ndarray, block_elements: int = DEFAULT_BLOCK_ELEMENTS
) -> np.ndarray:
    """0-based rank of each row's ground-truth class, ``-1`` where ``gt_labels`` is ``-1``.

    Args:
        logits: ``(M, C)`` finite scores.
        gt_labels: ``(M,)`` int, in ``[0, C)`` or ``-1`` (invalid).
        block_elements: bound on the rows × classes handled at once.

    Returns:
        ``(M,)`` int64: the number of classes that outrank the ground truth, i.e. with a higher
        score, or an equal score and a lower index. ``gt ∈ top_X`` ⟺ ``rank < X``.
    """
    logits = np.asarray(logits)
    gt = np.asarray(gt_labels, dtype=np.int64)
    m, c = logits.shape
    ranks = np.full(m, -1, dtype=np.int64)
    rows = np.flatnonzero(gt >= 0)
    class_index = np.arange(c)
    step = max(1, block_elements // max(c, 1))
    for start in range(0, len(rows), step):
        block = rows[start : start + step]
        scores = logits[block]
        labels = gt[block]
        gt_score = scores[np.arange(len(block)), labels][:, None]
        higher = scores > gt_score
        tied_before = (scores == gt_score) & (class_index[None, :] < labels[:, None])
        ranks[block] = np.count_nonzero(higher | tied_before, axis=1)
    return ranks


def top_classes(
    logits: np.ndarray, k: int, block_elements: int = DEFAULT_BLOCK_ELEMENTS
) -> np.ndarray:
    """The ``k`` best classes of each row, best first, under the module's tie rule.

    Args:
        logits: ``(M, C)`` finite scores.
        k: how many classes; clamped to ``C``.

    Returns:
        ``(M, min(k, C))`` int64 class indices.
    """
    logits = np.asarray(logits)
    m, c = logits.shape
    k = clamp_topk(k, c)
    if k < 1:
        raise ValueError(f"k must be >= 1, got {k}")
    out = np.empty((m, k), dtype=np.int64)
    step = max(1, block_elements // max(c, 1))
    for start in range(0, m, step):
        scores = logits[start : start + step]
        if k <= _ARGMAX_MAX_K:
            out[start : start + step] = _top_by_argmax(scores, k)
        else:
            out[start : start + step] = np.argsort(-scores, axis=1, kind="stable")[:, :k]
    return out


#: Up to this k, k passes of argmax beat a full sort of every row.
_ARGMAX_MAX_K = 16


def _top_by_argmax(scores: np.ndarray, k: int) -> np.ndarray:
    """k passes of argmax, each masking the winner; argmax returns the first maximum, i.e. the
    lowest index among tied scores, so the order is the stable-sort order."""
    work = np.array(scores, dtype=np.float64)
    rows = np.arange(len(work))
    out = np.empty((len(work), k), dtype=np.int64)
    for i in range(k):
        best = np.argmax(work, axis=1)
        out[:, i] = best
        work[rows, best] = -np.inf
    return out
