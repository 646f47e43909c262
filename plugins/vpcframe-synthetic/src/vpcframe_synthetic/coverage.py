"""How a test session's poses relate to the training session's (used to pick test routes).

Which test images are invalid is the core's one ground-truth rule,
:func:`vpcframe.api.match_to_training` with its default bounds (``gt.*``): a world is planned
for the rule a default run scores with.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from vpcframe.api import Poses, heading_difference_deg, match_to_training

#: Test poses with training poses this close (metres) that all drive the other way, by more
#: than :data:`OPPOSITE_DEG`, are on paths driven in the opposite direction.
NEAR_M = 5.0
OPPOSITE_DEG = 150.0


@dataclass(frozen=True)
class Overlap:
    """Shares of the test poses.

    Attributes:
        invalid: without a ground-truth match (the rule's invalid images).
        opposite: near training poses (within :data:`NEAR_M`) that all drive the other way
            (heading difference over :data:`OPPOSITE_DEG`): paths driven in the opposite direction.
        novel: without a ground-truth match whatever the heading (no training pose within the
            rule's distance at all).
    """

    invalid: float
    opposite: float
    novel: float


def _poses(xy: np.ndarray, yaw: np.ndarray) -> Poses:
    return Poses(np.arange(len(xy), dtype=np.int64), np.asarray(xy, float), np.asarray(yaw, float))


def pose_overlap(train_xy: np.ndarray, train_yaw: np.ndarray, test_xy: np.ndarray,
                 test_yaw: np.ndarray) -> Overlap:
    """Compare test poses ``(M, 2), (M,)`` with training poses ``(N, 2), (N,)`` (metres, radians)."""
    train, test = _poses(train_xy, train_yaw), _poses(test_xy, test_yaw)
    invalid = match_to_training(train, test) < 0
    novel = match_to_training(train, test, max_heading_deg=180.0) < 0  # 180°: any heading
    near = cKDTree(train.xy).query_ball_point(test.xy, r=NEAR_M)
    opposite = np.array([bool(n) and bool(np.all(heading_difference_deg(train.yaw[n], test.yaw[i])
                                                   > OPPOSITE_DEG)) for i, n in enumerate(near)])
    return Overlap(float(invalid.mean()), float(opposite.mean()), float(novel.mean()))
