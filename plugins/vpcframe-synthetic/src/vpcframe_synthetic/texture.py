"""Procedural texture helpers: anti-aliased pulse trains and tileable value noise."""

from __future__ import annotations

import numpy as np


def pulse(x: np.ndarray, period: np.ndarray, duty: np.ndarray, width: np.ndarray) -> np.ndarray:
    """Box-filtered periodic pulse: the share of ``[x - width/2, x + width/2]`` that lies in the
    "on" part ``[k*period, k*period + duty*period)`` of some period ``k``.

    Filtering by the pixel footprint ``width`` (same unit as ``x``) makes fine patterns fade to
    their mean (``duty``) instead of aliasing. All arguments broadcast; result in [0, 1].
    """
    period = np.asarray(period, dtype=np.float32)
    on = np.asarray(duty, dtype=np.float32) * period
    width = np.maximum(np.asarray(width, dtype=np.float32), 1e-4)

    def integral(y: np.ndarray) -> np.ndarray:
        n = np.floor(y / period)
        return n * on + np.minimum(y - n * period, on)

    return np.clip((integral(x + 0.5 * width) - integral(x - 0.5 * width)) / width, 0.0, 1.0)


def window_step(x: np.ndarray, lo: np.ndarray, hi: np.ndarray, width: np.ndarray) -> np.ndarray:
    """Box-filtered indicator of ``lo <= x < hi`` with filter ``width`` (broadcasting),
    in [0, 1]."""
    width = np.maximum(width, 1e-4)
    a = np.clip(x + 0.5 * width, lo, hi)
    b = np.clip(x - 0.5 * width, lo, hi)
    return (a - b) / width


def value_noise(rng: np.random.Generator, size: int, octaves: int = 4,
                base_cells: int = 4) -> np.ndarray:
    """``(size, size)`` float32 tileable fractal value noise in [0, 1] (``size`` a power of 2):
    ``octaves`` layers of ``base_cells * 2**o`` lattice cells across, halving in amplitude."""
    out = np.zeros((size, size), dtype=np.float64)
    total = 0.0
    for o in range(octaves):
        cells = base_cells * 2**o
        if cells > size:
            break
        lattice = rng.random((cells, cells))
        t = (np.arange(size) + 0.5) * cells / size
        i0 = np.floor(t).astype(int) % cells
        i1 = (i0 + 1) % cells
        f = t - np.floor(t)
        f = f * f * (3 - 2 * f)
        rows = lattice[i0] * (1 - f)[:, None] + lattice[i1] * f[:, None]
        layer = rows[:, i0] * (1 - f)[None, :] + rows[:, i1] * f[None, :]
        amp = 0.5**o
        out += amp * layer
        total += amp
    out /= total
    out = (out - out.min()) / max(out.max() - out.min(), 1e-9)
    return out.astype(np.float32)
