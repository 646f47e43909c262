"""Small geometric helpers shared by ground truth, strategies and metrics."""

from __future__ import annotations

import numpy as np


def heading_difference_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Absolute heading difference in degrees, wrapped to [0, 180].

    ``a`` and ``b`` are yaw angles in radians (any range, broadcastable).
    """
    d = np.mod(np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64), 2 * np.pi)
    d = np.minimum(d, 2 * np.pi - d)
    return np.degrees(d)


def wrap_angle(yaw: np.ndarray) -> np.ndarray:
    """Yaw in radians wrapped to [-pi, pi)."""
    return (np.asarray(yaw, dtype=np.float64) + np.pi) % (2 * np.pi) - np.pi
