"""Check, before any image is decoded, that a test session can be scored against a training
session: some test pose lies near some training pose.

The exact ground truth (heading within ``gt.max_heading_deg``, nearest within
``gt.max_distance_m``) is computed later by the pipeline; this is the coarse check that
catches the wrong date, the wrong folder or a different coordinate frame, which would
otherwise surface as "no test image has a valid ground truth" only after every image of both
sessions was decoded and the features were extracted.
"""

from __future__ import annotations

import numpy as np

from vpcframe.data.errors import DataFormatError
from vpcframe.types import Poses

#: A test session none of whose poses lies within this many metres of a training pose cannot
#: have any valid ground truth under any sensible ``gt.max_distance_m``.
MAX_OVERLAP_DISTANCE_M = 100.0


def nearest_distances(train_xy: np.ndarray, test_xy: np.ndarray) -> np.ndarray:
    """``(M,)`` metres from each test position to the nearest training position."""
    from scipy.spatial import cKDTree

    return cKDTree(np.asarray(train_xy, dtype=np.float64)).query(
        np.asarray(test_xy, dtype=np.float64), k=1)[0]


def check_pose_overlap(train: Poses, test: Poses, train_name: str, test_name: str,
                       max_distance_m: float = MAX_OVERLAP_DISTANCE_M) -> int:
    """Raise :class:`DataFormatError` naming both sessions when no test pose is within
    ``max_distance_m`` of a training pose. Returns how many test poses are."""
    if len(train) == 0 or len(test) == 0:
        raise DataFormatError(f"session {train_name if len(train) == 0 else test_name} has no pose")
    dist = nearest_distances(train.xy, test.xy)
    n_near = int(np.count_nonzero(dist <= max_distance_m))
    if n_near == 0:
        raise DataFormatError(
            f"the test session {test_name} does not overlap the training session {train_name}: "
            f"its nearest pose is {float(dist.min()):.0f} m from any training pose (more than "
            f"{max_distance_m:g} m), so no test image can have a ground truth; check the dates, "
            f"folders and coordinate frames"
        )
    return n_near


__all__ = ["MAX_OVERLAP_DISTANCE_M", "check_pose_overlap", "nearest_distances"]
