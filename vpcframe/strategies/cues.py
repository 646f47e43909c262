"""The time and location cues: a scalar per image, and its split into K equal intervals."""

from __future__ import annotations

import numpy as np

from vpcframe.types import Poses

#: Names of the cues a strategy can split along.
CUES = ("time", "location")


def cue_values(poses: Poses, cue: str) -> np.ndarray:
    """``(N,)`` non-decreasing cue of each image.

    ``"time"``: ``utime`` as int64 microseconds. ``"location"``: cumulative travel distance in
    metres (float64, sum of Euclidean steps between consecutive poses, 0 at the first image).
    """
    if cue == "time":
        return np.asarray(poses.utime, dtype=np.int64)
    if cue == "location":
        return poses.travelled_distance()
    raise ValueError(f"unknown cue {cue!r}; expected one of {CUES}")


def equal_intervals(values: np.ndarray, K: int) -> np.ndarray:
    """Index in ``0..K-1`` of the equal-width interval holding each value.

    The span ``[v0, v1]`` between the first and last value (``values`` is non-decreasing) is cut
    into K intervals ``[v0 + k L/K, v0 + (k+1) L/K)``, ``L = v1 - v0``; the last one is closed so
    that ``v1`` falls into interval K-1. If ``L == 0`` every value is in interval 0. Integer
    input (microseconds) is binned with exact integer arithmetic, so a value on a boundary always
    starts the next interval.

    Args:
        values: ``(N,)`` non-decreasing int64 or float64.
        K: number of intervals, >= 1.

    Returns:
        ``(N,)`` int64 interval indices (some intervals may hold no value).
    """
    values = np.asarray(values)
    if K < 1:
        raise ValueError(f"K must be >= 1, got {K}")
    if len(values) == 0:
        return np.zeros(0, dtype=np.int64)
    if np.issubdtype(values.dtype, np.integer):
        offset = values.astype(np.int64) - np.int64(values[0])
        span = int(offset[-1])
        if span == 0:
            return np.zeros(len(values), dtype=np.int64)
        if span <= np.iinfo(np.int64).max // K:
            index = (offset * np.int64(K)) // np.int64(span)
            return np.minimum(index, K - 1).astype(np.int64)
        values = offset.astype(np.float64)
    v = values.astype(np.float64)
    span_f = float(v[-1] - v[0])
    if span_f <= 0.0:
        return np.zeros(len(v), dtype=np.int64)
    index = np.floor((v - v[0]) * K / span_f).astype(np.int64)
    return np.clip(index, 0, K - 1)
