"""Ground truth of test images (docs/METHOD.md, section 3).

For a test image, the candidates are the training images whose heading differs from its own by
at most ``max_heading_deg`` (the difference wrapped to [0°, 180°], so 179° and -179° are 2°
apart); the match is the candidate nearest in (x, y); the image is *invalid* (``-1``) when there
is no candidate or the nearest is farther than ``max_distance_m``. Both bounds are inclusive,
up to :data:`HEADING_TOLERANCE_DEG` and :data:`DISTANCE_TOLERANCE_M`, which absorb the rounding
of radian/degree conversions (``radians(179)`` and ``radians(-179)`` come out 1.99999...98°
apart, ``radians(0)`` and ``radians(20)`` 19.99999...98°, others a hair over). Among candidates
at the same distance the lowest training index wins.

:func:`match_to_training` gives exactly this rule's answer without comparing all pairs. The
circle of headings is cut into ``B = floor(360 / (max_heading_deg + margin))`` equal bins, each
at least ``max_heading_deg`` wide, so that every candidate of a test image in bin ``b`` lies in
bins ``b-1, b, b+1``. One ``cKDTree`` per bin holds the training images of those three bins;
each test image asks its tree for its ``k`` nearest neighbours within ``max_distance_m``, keeps
those whose heading passes, and ``k`` grows fourfold for the few test images whose answer is not
yet certain (every neighbour returned failed the heading test, or a tie may lie beyond them).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from vpcframe.geometry import heading_difference_deg
from vpcframe.types import Poses
from vpcframe.validation import check_real

#: A candidate's heading difference may exceed ``max_heading_deg`` by this much (degrees).
HEADING_TOLERANCE_DEG = 1e-9
#: A match may lie this much (metres) beyond ``max_distance_m``.
DISTANCE_TOLERANCE_M = 1e-9
#: Extra width (degrees) of the heading bins over ``max_heading_deg``: keeps the three-bin
#: window safe against the tolerance and rounding in the degree conversions.
_BIN_MARGIN_DEG = 1e-6
#: Relative slack for comparing kd-tree distances with exactly recomputed ones.
_DIST_SLACK = 1e-9
_K_START = 8
#: Upper bound on the number of heading bins (a tiny max_heading_deg needs no more).
_MAX_BINS = 720


def check_gt_bounds(max_heading_deg: Any, max_distance_m: Any) -> tuple[float, float]:
    """The ground-truth bounds as floats: ``max_heading_deg`` in [0, 180] (a heading difference
    is folded into [0°, 180°], docs/METHOD.md section 2), ``max_distance_m`` > 0 metres.

    The one rule for both bounds, used by :func:`match_to_training` and by the ``gt`` config
    section (``vpcframe/config/schema.py``). Raises ``ValueError`` naming ``gt.<key>``.
    """
    return (check_real("gt.max_heading_deg", max_heading_deg, 0.0, 180.0),
            check_real("gt.max_distance_m", max_distance_m, 0.0, low_open=True))


def _check(poses: Poses, name: str) -> None:
    if not isinstance(poses, Poses):
        raise TypeError(f"{name} must be a vpcframe.types.Poses, got {type(poses).__name__}")
    if not (np.all(np.isfinite(poses.xy)) and np.all(np.isfinite(poses.yaw))):
        raise ValueError(f"{name} poses must be finite (no NaN/inf in xy or yaw)")


def _distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Euclidean distance of matching rows of ``(..., 2)`` arrays (the rule's metric)."""
    d = a - b
    return np.sqrt(d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1])


def match_to_training(
    train: Poses, test: Poses, max_heading_deg: float = 20.0, max_distance_m: float = 18.0
) -> np.ndarray:
    """Index of the ground-truth training image of every test image, ``-1`` where invalid.

    Args:
        train: the N training poses (metres, radians).
        test: the M test poses.
        max_heading_deg: largest heading difference of a candidate, degrees in [0, 180]
            (``180`` admits every training image).
        max_distance_m: largest distance of a valid match, metres (``> 0``).

    Returns:
        ``(M,)`` int64: an index into ``train`` or ``-1``.

    Raises:
        ValueError: a bound is out of range (the rule of ``gt.*``,
            :func:`check_gt_bounds`), or a pose is not finite.
    """
    max_heading_deg, max_distance_m = check_gt_bounds(max_heading_deg, max_distance_m)
    _check(train, "train")
    _check(test, "test")
    out = np.full(len(test), -1, dtype=np.int64)
    if len(train) == 0 or len(test) == 0:
        return out

    max_heading = float(max_heading_deg) + HEADING_TOLERANCE_DEG
    max_dist = float(max_distance_m) + DISTANCE_TOLERANCE_M
    for members, queries in _heading_groups(train.yaw, test.yaw, max_heading):
        if len(members):
            out[queries] = _match_group(train, test, members, queries, max_heading, max_dist)
    return out


def _heading_groups(
    train_yaw: np.ndarray, test_yaw: np.ndarray, max_heading: float
) -> list[tuple[np.ndarray, np.ndarray]]:
    """``(training indices, test indices)`` pairs: every test index appears in exactly one
    pair, whose training indices include all of that test image's heading candidates."""
    n_bins = min(_MAX_BINS, int(360.0 // (max_heading + _BIN_MARGIN_DEG)))
    if n_bins <= 3:  # the three-bin window is the whole circle: one group
        return [(np.arange(len(train_yaw)), np.arange(len(test_yaw)))]
    width = 360.0 / n_bins  # >= max_heading + margin, as fewer bins only widen them
    train_bin = _heading_bin(train_yaw, width, n_bins)
    test_bin = _heading_bin(test_yaw, width, n_bins)
    by_bin = np.argsort(train_bin, kind="stable")
    starts = np.searchsorted(train_bin[by_bin], np.arange(n_bins + 1))
    groups = []
    for b in np.unique(test_bin):
        window = [(b + d) % n_bins for d in (-1, 0, 1)]
        members = np.sort(np.concatenate([by_bin[starts[w]:starts[w + 1]] for w in window]))
        groups.append((members, np.flatnonzero(test_bin == b)))
    return groups


def _heading_bin(yaw: np.ndarray, width: float, n_bins: int) -> np.ndarray:
    """Bin ``0..n_bins-1`` of each heading (degrees in [0, 360) cut into equal bins)."""
    deg = np.mod(np.degrees(yaw), 360.0)
    return np.minimum((deg // width).astype(np.int64), n_bins - 1)


def _match_group(
    train: Poses, test: Poses, members: np.ndarray, queries: np.ndarray, max_heading: float,
    max_dist: float,
) -> np.ndarray:
    """The rule's answer for test images ``queries`` among training images ``members``
    (which include every candidate of every query); the bounds already include tolerances."""
    from scipy.spatial import cKDTree  # composing a config (gt's rule) needs no scipy

    tree = cKDTree(train.xy[members])
    bound = max_dist * (1 + _DIST_SLACK) + _DIST_SLACK  # never cuts off a point at max_dist
    result = np.full(len(queries), -1, dtype=np.int64)
    pending = np.arange(len(queries))
    k = _K_START
    while len(pending):
        kk = min(k, len(members))
        q = queries[pending]
        tree_dist, local = tree.query(test.xy[q], k=kk, distance_upper_bound=bound)
        tree_dist, local = tree_dist.reshape(len(q), kk), local.reshape(len(q), kk)
        found = local < len(members)  # missing neighbours come back as index len(members)
        idx = members[np.where(found, local, 0)]
        dist = np.where(found, _distance(train.xy[idx], test.xy[q][:, None, :]), np.inf)
        ok = found & (heading_difference_deg(train.yaw[idx], test.yaw[q][:, None]) <= max_heading)
        ok &= dist <= max_dist
        best_dist = np.where(ok, dist, np.inf).min(axis=1)
        # Lowest index among the candidates at the best distance.
        tied = ok & (dist == best_dist[:, None])
        best_idx = np.where(tied, idx, np.iinfo(np.int64).max).min(axis=1)
        # Certain when fewer than kk neighbours lie within the bound (all were seen), or when
        # the farthest one returned is strictly beyond the best candidate (no tie hides past it).
        exhausted = ~found[:, -1] | (kk == len(members))
        last = np.where(found[:, -1], tree_dist[:, -1], 0.0)
        beyond = np.isfinite(best_dist) & (best_dist < last - _DIST_SLACK * (1 + last))
        done = exhausted | beyond
        has = done & np.isfinite(best_dist)
        result[pending[has]] = best_idx[has]
        pending = pending[~done]
        k *= 4
    return result


def ground_truth_labels(match: np.ndarray, train_labels: np.ndarray) -> np.ndarray:
    """Class of each test image's match: ``train_labels[match]``, ``-1`` where ``match == -1``.

    Args:
        match: ``(M,)`` integer training indices or ``-1`` (from :func:`match_to_training`).
        train_labels: ``(N,)`` integer class of each training image.

    Returns:
        ``(M,)`` int64.

    Raises:
        ValueError: wrong dimensions or an index outside ``-1..N-1``.
    """
    match = np.asarray(match)
    train_labels = np.asarray(train_labels)
    if match.ndim != 1 or train_labels.ndim != 1:
        raise ValueError(
            f"match and train_labels must be 1-D, got shapes {match.shape} and {train_labels.shape}"
        )
    if len(match) and not np.issubdtype(match.dtype, np.integer):
        raise ValueError(f"match must hold integers, got dtype {match.dtype}")
    if len(match) and (match.min() < -1 or match.max() >= len(train_labels)):
        raise ValueError(
            f"match values must lie in -1..{len(train_labels) - 1}, "
            f"got {match.min()}..{match.max()}"
        )
    out = np.full(len(match), -1, dtype=np.int64)
    valid = match >= 0
    out[valid] = train_labels[match[valid]]
    return out
