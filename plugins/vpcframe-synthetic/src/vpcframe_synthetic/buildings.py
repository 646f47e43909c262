"""Building footprints: rectangles and L-shapes inside the campus's building blocks, set back
from the paths, and a broken row of town buildings outside the ring road; storeys and heights.
Polygons are counter-clockwise (see :mod:`vpcframe_synthetic.objects`)."""

from __future__ import annotations

import numpy as np

from vpcframe_synthetic import network as net
from vpcframe_synthetic.objects import Buildings
from vpcframe_synthetic.raster import DistanceField


def _signed_area(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _ccw(poly: np.ndarray) -> np.ndarray:
    return poly if _signed_area(poly) > 0 else poly[::-1].copy()


def _boundary_points(poly: np.ndarray, step: float = 0.5) -> np.ndarray:
    closed = np.concatenate([poly, poly[:1]])
    return net.resample_polyline(closed, step)


def _footprint(rng: np.random.Generator, A: float, B: float) -> tuple[np.ndarray, list[np.ndarray]]:
    """A rectangle or L-shape of extent ``A × B`` centred at 0: ``(polygon, parts)``."""
    rect = np.array([[0, 0], [A, 0], [A, B], [0, B]], dtype=np.float64)
    if min(A, B) >= 14.0 and rng.random() < 0.45:
        na, nb = A * rng.uniform(0.3, 0.55), B * rng.uniform(0.3, 0.55)
        poly = np.array([[0, 0], [A, 0], [A, B - nb], [A - na, B - nb], [A - na, B], [0, B]])
        parts = [np.array([[0, 0], [A, 0], [A, B - nb], [0, B - nb]]),
                 np.array([[0, B - nb], [A - na, B - nb], [A - na, B], [0, B]])]
    else:
        poly, parts = rect, [rect]
    flip = np.array([rng.choice([-1.0, 1.0]), rng.choice([-1.0, 1.0])])
    centre = np.array([A / 2, B / 2])
    poly = (poly - centre) * flip
    parts = [(p - centre) * flip for p in parts]
    return poly, parts


def _place_buildings(
    network: net.PathNetwork, path_dist: DistanceField, rng: np.random.Generator
) -> tuple[list[np.ndarray], list[list[np.ndarray]]]:
    polygons: list[np.ndarray] = []
    parts_all: list[list[np.ndarray]] = []
    for blk in network.blocks:
        if blk.kind != "buildings":
            continue
        c = blk.corners
        centre = c.mean(axis=0)
        e1 = (c[1] - c[0]) + (c[2] - c[3])
        e1 /= np.linalg.norm(e1)
        e2 = np.array([-e1[1], e1[0]])
        if e2 @ (c[3] - c[0]) < 0:
            e2 = -e2
        a = (c - centre) @ e1
        b = (c - centre) @ e2
        setback = 3.5 + rng.uniform(1.5, 3.5)
        a_lo, a_hi = max(a[0], a[3]) + setback, min(a[1], a[2]) - setback
        b_lo, b_hi = max(b[0], b[1]) + setback, min(b[2], b[3]) - setback
        if a_hi - a_lo < 8 or b_hi - b_lo < 8:
            continue
        long_a = (a_hi - a_lo) >= (b_hi - b_lo)
        span = (a_hi - a_lo) if long_a else (b_hi - b_lo)
        n_parts = int(rng.choice([1, 2, 3], p=[0.3, 0.45, 0.25]))
        n_parts = min(n_parts, max(1, int(span // 15)))
        gap = rng.uniform(6.0, 10.0)
        cell = (span - gap * (n_parts - 1)) / n_parts
        for k in range(n_parts):
            lo = (a_lo if long_a else b_lo) + k * (cell + gap)
            if long_a:
                box = (lo, lo + cell, b_lo, b_hi)
            else:
                box = (a_lo, a_hi, lo, lo + cell)
            A = (box[1] - box[0]) * rng.uniform(0.75, 1.0)
            B = (box[3] - box[2]) * rng.uniform(0.7, 1.0)
            ca = rng.uniform(box[0] + A / 2, box[1] - A / 2)
            cb = rng.uniform(box[2] + B / 2, box[3] - B / 2)
            poly, parts = _footprint(rng, A, B)
            angle = rng.uniform(-0.09, 0.09) if rng.random() < 0.3 else 0.0
            rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
            frame = np.stack([e1, e2])  # local (a, b) → world

            def to_world(pts: np.ndarray, scale: float) -> np.ndarray:
                local = (pts * scale) @ rot.T + np.array([ca, cb])
                return centre + local @ frame

            for scale in (1.0, 0.88, 0.76, 0.64):
                world_poly = to_world(poly, scale)
                if path_dist.at(_boundary_points(world_poly)).min() >= 2.0:
                    polygons.append(_ccw(world_poly))
                    parts_all.append([_ccw(to_world(p, scale)) for p in parts])
                    break
    return polygons, parts_all


def _outer_buildings(network: net.PathNetwork, path_dist: DistanceField,
                     taken: list[np.ndarray], rng: np.random.Generator
                     ) -> tuple[list[np.ndarray], list[list[np.ndarray]]]:
    """A broken row of buildings just outside the ring road (the town around the campus),
    so that no view looks out onto an empty horizon."""
    centre = network.nodes.mean(axis=0)
    polygons: list[np.ndarray] = []
    occupied = [p for p in taken]
    for e, line in enumerate(network.polylines):
        if network.kinds[e] != net.ROAD:
            continue
        a, b = line[0], line[-1]
        along = (b - a) / np.linalg.norm(b - a)
        out = np.array([along[1], -along[0]])
        if out @ (0.5 * (a + b) - centre) < 0:
            out = -out
        L = float(np.linalg.norm(b - a))
        pos = rng.uniform(0.0, 8.0)
        while pos < L:
            width = rng.uniform(16.0, 36.0)
            depth = rng.uniform(12.0, 24.0)
            setback = network.widths[e] / 2 + rng.uniform(2.5, 5.0)
            p0 = a + along * pos + out * setback
            rect = np.array([p0, p0 + along * width, p0 + along * width + out * depth,
                             p0 + out * depth])
            pos += width + rng.uniform(4.0, 12.0)
            if path_dist.at(_boundary_points(rect)).min() < 2.0:
                continue
            c = rect.mean(axis=0)
            grown = c + 1.35 * (rect - c)
            if any(_overlaps(grown, q) for q in occupied):
                continue
            rect = _ccw(rect)
            polygons.append(rect)
            occupied.append(rect)
    return polygons, [[p] for p in polygons]


def _overlaps(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two convex polygons intersect (separating axis test)."""
    for poly in (a, b):
        edges = np.roll(poly, -1, axis=0) - poly
        for nx, ny in np.stack([edges[:, 1], -edges[:, 0]], axis=1):
            pa, pb = a @ (nx, ny), b @ (nx, ny)
            if pa.max() < pb.min() or pb.max() < pa.min():
                return False
    return True


def _entrance_walls(polygons: list[np.ndarray], path_dist: DistanceField) -> np.ndarray:
    out = []
    for poly in polygons:
        nxt = np.roll(poly, -1, axis=0)
        d = nxt - poly
        length = np.linalg.norm(d, axis=1)
        normal = np.stack([d[:, 1], -d[:, 0]], axis=1) / length[:, None]
        probe = 0.5 * (poly + nxt) + 2.0 * normal
        score = path_dist.at(probe) + np.where(length >= 5.0, 0.0, 1e4)
        out.append(int(np.argmin(score)))
    return np.array(out, dtype=np.int64)


def make_buildings(network: net.PathNetwork, path_dist: DistanceField,
                   rng: np.random.Generator) -> Buildings:
    """The campus buildings inside the building blocks, and a row of town buildings outside
    the ring road, at least 2 m from every path (``path_dist``), drawn from ``rng``."""
    polygons, parts = _place_buildings(network, path_dist, rng)
    outer, outer_parts = _outer_buildings(network, path_dist, polygons, rng)
    polygons, parts = polygons + outer, parts + outer_parts
    floor_h = rng.uniform(3.2, 4.0, len(polygons))
    floors = rng.choice([2, 3, 4, 5, 6], size=len(polygons), p=[0.15, 0.3, 0.3, 0.15, 0.1])
    floors = np.where(rng.random(len(polygons)) < 0.08, rng.integers(8, 12, len(polygons)), floors)
    heights = floors * floor_h + rng.uniform(0.4, 1.0, len(polygons))
    return Buildings(
        polygons=tuple(polygons), parts=tuple(tuple(p) for p in parts),
        heights=heights, floor_h=floor_h,
        entrance_wall=_entrance_walls(polygons, path_dist),
    )
