"""A metric raster over the campus and the few drawing operations the world needs.

Cell ``(r, c)`` covers ``x in [x0 + r*res, x0 + (r+1)*res)`` and ``y in [y0 + c*res, ...)``:
rows run north (x), columns east (y), like the world's coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from matplotlib.path import Path as MplPath
from scipy.ndimage import distance_transform_edt


@dataclass(frozen=True)
class Grid:
    """Geometry of a raster: ``origin`` ``(x0, y0)`` in metres, ``res`` metres per cell,
    ``shape`` ``(rows, cols)``."""

    origin: tuple[float, float]
    res: float
    shape: tuple[int, int]

    @staticmethod
    def covering(lo: np.ndarray, hi: np.ndarray, res: float) -> "Grid":
        """The grid of cell size ``res`` covering the box ``lo..hi`` (``(2,)`` metres)."""
        shape = tuple(int(np.ceil((h - l) / res)) for l, h in zip(lo, hi))
        return Grid((float(lo[0]), float(lo[1])), float(res), shape)  # type: ignore[arg-type]

    def cell_centres(self, r0: int, r1: int, c0: int, c1: int) -> tuple[np.ndarray, np.ndarray]:
        """``(x, y)`` of the centres of rows ``r0:r1`` and cols ``c0:c1`` (broadcastable)."""
        x = self.origin[0] + (np.arange(r0, r1) + 0.5) * self.res
        y = self.origin[1] + (np.arange(c0, c1) + 0.5) * self.res
        return x[:, None], y[None, :]

    def window(self, lo: np.ndarray, hi: np.ndarray) -> tuple[int, int, int, int]:
        """Row/col bounds ``(r0, r1, c0, c1)`` of the cells touching the box ``lo..hi``."""
        r0 = int(np.clip(np.floor((lo[0] - self.origin[0]) / self.res), 0, self.shape[0]))
        r1 = int(np.clip(np.ceil((hi[0] - self.origin[0]) / self.res), 0, self.shape[0]))
        c0 = int(np.clip(np.floor((lo[1] - self.origin[1]) / self.res), 0, self.shape[1]))
        c1 = int(np.clip(np.ceil((hi[1] - self.origin[1]) / self.res), 0, self.shape[1]))
        return r0, r1, c0, c1

    def index(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cell ``(rows, cols)`` of points ``(..., 2)`` and a mask of those inside the grid."""
        r = np.floor((xy[..., 0] - self.origin[0]) / self.res).astype(np.int64)
        c = np.floor((xy[..., 1] - self.origin[1]) / self.res).astype(np.int64)
        inside = (r >= 0) & (r < self.shape[0]) & (c >= 0) & (c < self.shape[1])
        return np.clip(r, 0, self.shape[0] - 1), np.clip(c, 0, self.shape[1] - 1), inside


def fill_polygon(grid: Grid, out: np.ndarray, polygon: np.ndarray, value) -> None:
    """Set ``out`` (``grid.shape`` + channels) to ``value`` in cells whose centre is inside
    ``polygon`` ``(P, 2)``."""
    r0, r1, c0, c1 = grid.window(polygon.min(0), polygon.max(0))
    if r1 <= r0 or c1 <= c0:
        return
    x, y = grid.cell_centres(r0, r1, c0, c1)
    pts = np.stack(np.broadcast_arrays(x, y), axis=-1).reshape(-1, 2)
    inside = MplPath(polygon).contains_points(pts).reshape(r1 - r0, c1 - c0)
    out[r0:r1, c0:c1][inside] = value


def segment_distance(x: np.ndarray, y: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points ``(x, y)`` (broadcastable arrays) to the segment ``a``–``b``."""
    d = b - a
    L2 = float(d @ d)
    if L2 == 0.0:
        return np.hypot(x - a[0], y - a[1])
    t = np.clip(((x - a[0]) * d[0] + (y - a[1]) * d[1]) / L2, 0.0, 1.0)
    return np.hypot(x - (a[0] + t * d[0]), y - (a[1] + t * d[1]))


def draw_polyline(grid: Grid, out: np.ndarray, line: np.ndarray, half_width: float, value,
                  where: np.ndarray | None = None) -> None:
    """Set ``out`` to ``value`` within ``half_width`` metres of the polyline ``(P, 2)``.

    ``where`` (same shape as ``grid.shape``, bool) restricts the cells that may change.
    """
    for a, b in zip(line[:-1], line[1:]):
        lo = np.minimum(a, b) - half_width
        hi = np.maximum(a, b) + half_width
        r0, r1, c0, c1 = grid.window(lo, hi)
        if r1 <= r0 or c1 <= c0:
            continue
        x, y = grid.cell_centres(r0, r1, c0, c1)
        mask = segment_distance(x, y, a, b) <= half_width
        if where is not None:
            mask &= where[r0:r1, c0:c1]
        out[r0:r1, c0:c1][mask] = value


def fill_disc(grid: Grid, out: np.ndarray, centre: np.ndarray, radius: float, value) -> None:
    """Set ``out`` to ``value`` in cells within ``radius`` of ``centre``."""
    r0, r1, c0, c1 = grid.window(centre - radius, centre + radius)
    if r1 <= r0 or c1 <= c0:
        return
    x, y = grid.cell_centres(r0, r1, c0, c1)
    mask = np.hypot(x - centre[0], y - centre[1]) <= radius
    out[r0:r1, c0:c1][mask] = value


class DistanceField:
    """Distance (m) to the nearest occupied cell of a boolean raster, looked up at points."""

    def __init__(self, grid: Grid, occupied: np.ndarray) -> None:
        self.grid = grid
        self.dist = distance_transform_edt(~occupied).astype(np.float32) * grid.res

    def at(self, xy: np.ndarray) -> np.ndarray:
        r, c, inside = self.grid.index(np.asarray(xy, dtype=np.float64))
        return np.where(inside, self.dist[r, c], 1e3)
