"""Heading bins: yaw (radians) to equal sectors of the compass."""

from __future__ import annotations

import math

import numpy as np


def n_heading_bins(alpha_deg: float) -> int:
    """Number of sectors of ``alpha_deg`` degrees covering 360° (the last one may be narrower)."""
    return max(1, math.ceil(360.0 / alpha_deg - 1e-9))


def heading_bins(yaw: np.ndarray, alpha_deg: float) -> np.ndarray:
    """``(N,)`` int64 sector of each yaw: sector b is ``[b·alpha, (b+1)·alpha)`` degrees in [0, 360).

    Args:
        yaw: ``(N,)`` radians, any range.
        alpha_deg: sector width in degrees, in (0, 360].

    Returns:
        ``(N,)`` int64 sectors ``0..ceil(360 / alpha) - 1``.
    """
    # rounded to 1e-9 degrees so that a yaw converted from whole degrees bins as written
    deg = np.mod(np.round(np.degrees(np.asarray(yaw, dtype=np.float64)), 9), 360.0)
    n_bins = n_heading_bins(alpha_deg)
    index = np.floor(deg / alpha_deg).astype(np.int64)
    return np.clip(index, 0, n_bins - 1) % n_bins
