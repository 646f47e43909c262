"""Hand-built trajectories for the strategy tests (positions in metres, x north, y east)."""

from __future__ import annotations

import numpy as np

from vpcframe.types import Poses

EAST = np.pi / 2
WEST = -np.pi / 2
NORTH = 0.0


def poses(xy, yaw=None, t_s=None) -> Poses:
    """Poses from positions, yaw (default: 0) and times in seconds (default: 1 s apart)."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    n = len(xy)
    yaw = np.zeros(n) if yaw is None else np.broadcast_to(np.asarray(yaw, float), (n,)).copy()
    t_s = np.arange(n, dtype=np.float64) if t_s is None else np.asarray(t_s, dtype=np.float64)
    return Poses(np.round(t_s * 1e6).astype(np.int64), xy, yaw)


def along_x(positions, yaw=NORTH, t_s=None) -> Poses:
    """Images on the line y = 0 at the given x positions."""
    x = np.asarray(positions, dtype=np.float64)
    return poses(np.column_stack([x, np.zeros_like(x)]), yaw, t_s)


def street_pass(y_from: float, y_to: float, x: float, step_m: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Positions and yaw of a drive along the street x = const from y_from to y_to."""
    n = int(round(abs(y_to - y_from) / step_m)) + 1
    y = np.linspace(y_from, y_to, n)
    yaw = EAST if y_to > y_from else WEST
    return np.column_stack([np.full(n, x), y]), np.full(n, yaw)


def join(*parts: tuple[np.ndarray, np.ndarray], dt_s: float = 1.0) -> Poses:
    """Concatenate (xy, yaw) parts into one session, images ``dt_s`` apart."""
    xy = np.concatenate([p[0] for p in parts])
    yaw = np.concatenate([p[1] for p in parts])
    return poses(xy, yaw, np.arange(len(xy)) * dt_s)


def two_appearances(mask_b) -> np.ndarray:
    """(N, 2) float32 features: appearance A at the origin, B far away, where ``mask_b``."""
    mask_b = np.asarray(mask_b, dtype=bool)
    f = np.zeros((len(mask_b), 2), dtype=np.float32)
    f[mask_b] = 10.0
    return f
