"""Pose tables shared by the loaders: cleaning, interpolation at image times, subsampling.

Units follow :mod:`vpcframe.types`: ``utime`` int64 microseconds, ``xy`` metres, ``yaw`` radians.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vpcframe.geometry import wrap_angle
from vpcframe.types import Poses
from vpcframe.validation import check_int


@dataclass(frozen=True)
class CleanTrack:
    """A pose track ready for interpolation, and what cleaning removed.

    Attributes:
        poses: time-sorted poses with strictly increasing ``utime`` and finite values; ``yaw``
            unwrapped (continuous, so that linear interpolation never jumps across ±π).
        n_nan: rows dropped because ``utime``, ``x``, ``y`` or ``yaw`` was NaN/inf.
        n_duplicate: rows dropped because an earlier row had the same ``utime``.
    """

    poses: Poses
    n_nan: int
    n_duplicate: int


def clean_track(utime: np.ndarray, x: np.ndarray, y: np.ndarray, yaw: np.ndarray) -> CleanTrack:
    """Drop non-finite rows, sort by time, drop repeated timestamps, unwrap yaw.

    Args:
        utime: ``(R,)`` microseconds (any numeric dtype; NaN allowed, such rows are dropped).
        x, y: ``(R,)`` metres.
        yaw: ``(R,)`` radians, any range.
    """
    utime = np.asarray(utime, dtype=np.float64)
    x, y, yaw = (np.asarray(a, dtype=np.float64) for a in (x, y, yaw))
    finite = np.isfinite(utime) & np.isfinite(x) & np.isfinite(y) & np.isfinite(yaw)
    n_nan = int(np.count_nonzero(~finite))
    t = np.rint(utime[finite]).astype(np.int64)
    order = np.argsort(t, kind="stable")
    t, xs, ys, yaws = t[order], x[finite][order], y[finite][order], yaw[finite][order]
    first = np.ones(len(t), dtype=bool)
    first[1:] = t[1:] != t[:-1]
    n_duplicate = int(np.count_nonzero(~first))
    t, xs, ys, yaws = t[first], xs[first], ys[first], yaws[first]
    yaws = np.unwrap(yaws) if len(yaws) else yaws
    poses = Poses(t, np.column_stack([xs, ys]).reshape(-1, 2), yaws)
    return CleanTrack(poses, n_nan, n_duplicate)


def heading_from_track(xy: np.ndarray, min_step_m: float = 0.05) -> np.ndarray:
    """Headings of a time-ordered track from its direction of travel.

    Each position gets the direction from its predecessor to its successor (the first and
    last position: to/from their one neighbour), ``atan2(dy, dx)`` in the convention of
    :class:`~vpcframe.types.Poses` (looking along ``(cos yaw, sin yaw)``). Where that chord
    is shorter than ``min_step_m`` (the robot stands still, or jitters in place) the heading
    of the last position that moved is kept; positions before the first movement take the
    first movement's heading.

    Args:
        xy: ``(N, 2)`` metres, in time order.
        min_step_m: chords shorter than this (metres) carry no heading.

    Returns:
        ``(N,)`` float64 radians in ``(-pi, pi]``.

    Raises:
        ValueError: if no chord reaches ``min_step_m`` (the track never moves: no direction).
    """
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    n = len(xy)
    if n == 0:
        return np.zeros(0)
    ahead = xy[np.minimum(np.arange(n) + 1, n - 1)]
    behind = xy[np.maximum(np.arange(n) - 1, 0)]
    chord = ahead - behind
    moved = np.hypot(chord[:, 0], chord[:, 1]) >= min_step_m
    if not moved.any():
        raise ValueError(f"cannot derive headings from a track that never moves "
                         f"{min_step_m} m between neighbouring positions ({n} positions)")
    heading = np.arctan2(chord[:, 1], chord[:, 0])
    # index of the last moving position at or before i (the first moving one before it)
    last = np.where(moved, np.arange(n), -1)
    last = np.maximum.accumulate(last)
    last[last < 0] = int(np.flatnonzero(moved)[0])
    return heading[last]


def interpolate_poses(track: Poses, utime: np.ndarray) -> tuple[np.ndarray, Poses]:
    """Poses at the times ``utime`` by linear interpolation of ``track``.

    ``track`` must have strictly increasing times and continuous (unwrapped) yaw, as
    :func:`clean_track` returns. Times outside ``[track.utime[0], track.utime[-1]]`` (inclusive)
    get no pose.

    Args:
        track: the cleaned ground-truth track.
        utime: ``(N,)`` int64 query times, sorted.

    Returns:
        ``(inside, poses)``: ``inside`` is the ``(N,)`` bool mask of the query times within the
        track's range; ``poses`` holds the ``inside.sum()`` interpolated poses, yaw wrapped to
        ``[-π, π)``.
    """
    utime = np.asarray(utime, dtype=np.int64)
    if len(track) == 0:
        inside = np.zeros(len(utime), dtype=bool)
    else:
        inside = (utime >= track.utime[0]) & (utime <= track.utime[-1])
    t = utime[inside]
    # Offsets from the first track time keep full float64 precision for 1e15-scale utimes.
    t0 = track.utime[0] if len(track) else 0
    tq, tk = (t - t0).astype(np.float64), (track.utime - t0).astype(np.float64)
    x = np.interp(tq, tk, track.xy[:, 0]) if len(t) else np.zeros(0)
    y = np.interp(tq, tk, track.xy[:, 1]) if len(t) else np.zeros(0)
    yaw = wrap_angle(np.interp(tq, tk, track.yaw)) if len(t) else np.zeros(0)
    return inside, Poses(t, np.column_stack([x, y]).reshape(-1, 2), yaw)


def subsample_indices(poses: Poses, every_nth: int = 1, min_distance_m: float = 0.0) -> np.ndarray:
    """Indices of the poses kept by the two subsampling rules, increasing.

    First every ``every_nth``-th pose is kept (0, n, 2n, ...); then, walking those in time
    order, a pose is kept only if the robot travelled at least ``min_distance_m`` metres along
    the trajectory (cumulative path length over *all* poses, so stops add nothing) since the
    last kept one. The first pose is always kept. ``every_nth=1, min_distance_m=0`` keeps all.

    Raises:
        ValueError: ``every_nth < 1`` or ``min_distance_m`` negative or not finite.
    """
    check_int("every_nth", every_nth, 1)
    if not np.isfinite(min_distance_m) or min_distance_m < 0:
        raise ValueError(f"min_distance_m must be a finite number >= 0, got {min_distance_m!r}")
    index = np.arange(0, len(poses), int(every_nth), dtype=np.int64)
    if min_distance_m <= 0 or len(index) == 0:
        return index
    travelled = poses.travelled_distance()[index]
    kept = [0]
    pos = 0
    while True:  # one searchsorted per kept pose: O(K log N)
        target = travelled[pos] + min_distance_m
        pos = max(pos + 1, int(np.searchsorted(travelled, target, side="left")))
        if pos >= len(index):
            break
        kept.append(pos)
    return index[np.asarray(kept, dtype=np.int64)]
