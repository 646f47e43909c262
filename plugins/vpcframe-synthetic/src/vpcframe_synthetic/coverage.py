"""How a test session's poses relate to the training session's (used to pick test routes)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from vpcframe.geometry import heading_difference_deg


@dataclass(frozen=True)
class Overlap:
    """Shares of the test poses.

    Attributes:
        invalid: with no training pose within ``max_distance_m`` whose heading is within
            ``max_heading_deg`` (the ground-truth rule's invalid images).
        opposite: near training poses (within ``near_m``) that all drive the other way
            (heading difference over 150°): paths driven in the opposite direction.
        novel: with no training pose within ``max_distance_m`` at all.
    """

    invalid: float
    opposite: float
    novel: float


def pose_overlap(train_xy: np.ndarray, train_yaw: np.ndarray, test_xy: np.ndarray,
                 test_yaw: np.ndarray, max_distance_m: float = 18.0,
                 max_heading_deg: float = 20.0, near_m: float = 5.0) -> Overlap:
    """Compare test poses ``(M, 2), (M,)`` with training poses ``(N, 2), (N,)``."""
    tree = cKDTree(train_xy)
    far = tree.query_ball_point(test_xy, r=max_distance_m)
    near = tree.query_ball_point(test_xy, r=near_m)
    invalid = np.ones(len(test_xy), dtype=bool)
    opposite = np.zeros(len(test_xy), dtype=bool)
    novel = np.array([len(f) == 0 for f in far])
    for i, (f, n) in enumerate(zip(far, near)):
        if f:
            invalid[i] = not np.any(heading_difference_deg(train_yaw[f], test_yaw[i])
                                    <= max_heading_deg)
        if n:
            opposite[i] = bool(np.all(heading_difference_deg(train_yaw[n], test_yaw[i]) > 150.0))
    return Overlap(float(invalid.mean()), float(opposite.mean()), float(novel.mean()))
