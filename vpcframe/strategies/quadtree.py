"""Adaptive square cells (PlaNet-style quadtree) over planar positions."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Square:
    """An axis-aligned square: lower corner ``(x0, y0)`` and ``side`` in metres."""

    x0: float
    y0: float
    side: float


def bounding_square(xy: np.ndarray) -> Square:
    """The square anchored at the minimum x and y whose side is the larger extent (>= 1e-9 m)."""
    lo = xy.min(axis=0)
    extent = float(np.max(xy.max(axis=0) - lo))
    return Square(float(lo[0]), float(lo[1]), max(extent, 1e-9))


def quadtree_leaves(xy: np.ndarray, root: Square, max_images: int, min_side: float) -> np.ndarray:
    """Leaf index of each position after splitting cells into four while they are too full.

    A cell is split into its four quadrants while it holds more than ``max_images`` positions
    and its quadrants would still be at least ``min_side`` metres wide (so a robot standing still
    cannot make the tree infinitely deep). A position on a quadrant boundary belongs to the upper
    quadrant. Only non-empty cells become leaves.

    Args:
        xy: ``(N, 2)`` float64 positions in metres (inside ``root``).
        root: the square to start from.
        max_images: split threshold (>= 1).
        min_side: smallest allowed cell side in metres (> 0).

    Returns:
        ``(N,)`` int64 leaf indices ``0..L-1`` in depth-first order.
    """
    leaves = np.empty(len(xy), dtype=np.int64)
    stack = [(np.arange(len(xy)), root)]
    n_leaves = 0
    while stack:
        index, cell = stack.pop()
        half = cell.side / 2.0
        if len(index) <= max_images or half < min_side:
            leaves[index] = n_leaves
            n_leaves += 1
            continue
        pts = xy[index]
        upper_x = pts[:, 0] >= cell.x0 + half
        upper_y = pts[:, 1] >= cell.y0 + half
        quadrant = upper_x.astype(np.int64) * 2 + upper_y
        for q in (3, 2, 1, 0):  # pushed in reverse so quadrant 0 is processed first
            members = index[quadrant == q]
            if len(members):
                child = Square(cell.x0 + half * (q // 2), cell.y0 + half * (q % 2), half)
                stack.append((members, child))
    return leaves
