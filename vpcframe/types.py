"""Core data types passed between pipeline stages.

Conventions used everywhere in vpcframe:

* time ``utime`` is int64 microseconds (NCLT's ``utime``);
* positions are metres, ``x`` north and ``y`` east, stored as an ``(N, 2)`` float64 array;
* ``yaw`` is radians (any range; heading differences are wrapped to [0, 180] degrees);
* images are ``(N, H, W, 3)`` uint8 RGB, upright, possibly a read-only memory map.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Poses:
    """Timestamped planar poses of one session, sorted by time.

    Attributes:
        utime: ``(N,)`` int64 microseconds, non-decreasing.
        xy: ``(N, 2)`` float64 metres (x north, y east).
        yaw: ``(N,)`` float64 radians.
    """

    utime: np.ndarray
    xy: np.ndarray
    yaw: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.utime)
        if self.xy.shape != (n, 2):
            raise ValueError(f"Poses.xy must have shape ({n}, 2), got {self.xy.shape}")
        if self.yaw.shape != (n,):
            raise ValueError(f"Poses.yaw must have shape ({n},), got {self.yaw.shape}")
        if n > 1 and np.any(np.diff(self.utime) < 0):
            raise ValueError("Poses.utime must be sorted in non-decreasing order")

    def __len__(self) -> int:
        return len(self.utime)

    def subset(self, index: np.ndarray) -> "Poses":
        """The poses at ``index`` (an integer or boolean array), still sorted by time."""
        return Poses(self.utime[index], self.xy[index], self.yaw[index])

    def travelled_distance(self) -> np.ndarray:
        """``(N,)`` float64 cumulative travel distance in metres, 0 at the first pose."""
        if len(self) == 0:
            return np.zeros(0)
        steps = np.linalg.norm(np.diff(self.xy, axis=0), axis=1)
        return np.concatenate([[0.0], np.cumsum(steps)])


@dataclass(frozen=True)
class Session:
    """One recorded drive: images with their poses.

    Attributes:
        name: human-readable id, e.g. the NCLT date ``"2012-03-31"``.
        poses: the pose of every image, same length as ``images``.
        images: ``(N, H, W, 3)`` uint8 RGB upright images (often a read-only memmap).
        fingerprint: a string that changes whenever the image content or the poses change
            (source files, resize parameters, ...). The feature cache keys on it.
        info: free-form facts about loading (counts of dropped/skipped images, ...), logged.
    """

    name: str
    poses: Poses
    images: np.ndarray
    fingerprint: str
    info: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.images.ndim != 4 or self.images.shape[-1] != 3 or self.images.dtype != np.uint8:
            raise ValueError(
                f"Session {self.name!r}: images must be (N, H, W, 3) uint8, "
                f"got {self.images.shape} {self.images.dtype}"
            )
        if len(self.images) != len(self.poses):
            raise ValueError(
                f"Session {self.name!r}: {len(self.images)} images but {len(self.poses)} poses"
            )

    def __len__(self) -> int:
        return len(self.poses)


@dataclass(frozen=True)
class SessionPair:
    """The training (mapping) session and the test (localization) session of one experiment."""

    train: Session
    test: Session
