"""The objects of a generated campus as flat arrays: buildings and their walls, trees, lamp
posts. Metres, ``x`` north, ``y`` east. Building polygons are counter-clockwise in the
``(x, y)`` plane (positive shoelace area), so each wall's outward normal is its direction
turned by -90°."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Buildings:
    """B buildings. ``polygons``: CCW ``(P_b, 2)`` footprints; ``parts``: the convex pieces
    (rectangles) each footprint is the union of (for shadows); ``heights``, ``floor_h``:
    ``(B,)`` metres; ``entrance_wall``: ``(B,)`` index of the wall facing a path."""

    polygons: tuple[np.ndarray, ...]
    parts: tuple[tuple[np.ndarray, ...], ...]
    heights: np.ndarray
    floor_h: np.ndarray
    entrance_wall: np.ndarray

    def __len__(self) -> int:
        return len(self.polygons)


@dataclass(frozen=True)
class Walls:
    """All building walls as S segments ``p → q`` (``(S, 2)`` each), with ``normal`` ``(S, 2)``
    outward unit normals, ``building`` ``(S,)`` owner, ``u0`` ``(S,)`` perimeter coordinate of
    ``p``, ``length`` ``(S,)``, ``z1`` ``(S,)`` wall top (walls stand on the ground)."""

    p: np.ndarray
    q: np.ndarray
    normal: np.ndarray
    building: np.ndarray
    u0: np.ndarray
    length: np.ndarray
    z1: np.ndarray


@dataclass(frozen=True)
class Trees:
    """T trees (``(T,)`` arrays unless noted, metres): ``xy`` ``(T, 2)``; ``conifer`` bool;
    trunk radius/height; crown radius and vertical extent ``crown_z0..crown_z1``; ``tone`` a
    colour factor near 1; ``phase`` a texture offset; ``street`` whether it lines a path."""

    xy: np.ndarray
    conifer: np.ndarray
    trunk_r: np.ndarray
    trunk_h: np.ndarray
    crown_r: np.ndarray
    crown_z0: np.ndarray
    crown_z1: np.ndarray
    tone: np.ndarray
    phase: np.ndarray
    street: np.ndarray

    def __len__(self) -> int:
        return len(self.xy)


@dataclass(frozen=True)
class Poles:
    """Q lamp posts: ``xy`` ``(Q, 2)``, ``height``, ``radius``, ``head_r`` ``(Q,)`` metres,
    ``colour`` ``(Q, 3)``."""

    xy: np.ndarray
    height: np.ndarray
    radius: np.ndarray
    head_r: np.ndarray
    colour: np.ndarray

    def __len__(self) -> int:
        return len(self.xy)


def building_walls(buildings: Buildings) -> Walls:
    """Segments of every building footprint, in perimeter order."""
    p, q, bid, u0 = [np.zeros((0, 2))], [np.zeros((0, 2))], [np.zeros(0, np.int64)], [np.zeros(0)]
    for b, poly in enumerate(buildings.polygons):
        nxt = np.roll(poly, -1, axis=0)
        lengths = np.linalg.norm(nxt - poly, axis=1)
        p.append(poly)
        q.append(nxt)
        bid.append(np.full(len(poly), b))
        u0.append(np.concatenate([[0.0], np.cumsum(lengths)[:-1]]))
    P, Q = np.concatenate(p), np.concatenate(q)
    d = Q - P
    length = np.linalg.norm(d, axis=1)
    normal = np.stack([d[:, 1], -d[:, 0]], axis=1).reshape(-1, 2) / length[:, None]
    building = np.concatenate(bid).astype(np.int64)
    return Walls(P, Q, normal, building, np.concatenate(u0), length,
                 buildings.heights[building].astype(np.float64))
