"""The procedural campus: path network, buildings with facades, trees, lamp posts and the
ground map. :func:`generate_world` is deterministic for ``(preset, seed)``.

Metres, ``x`` north, ``y`` east. Building polygons are counter-clockwise in the ``(x, y)``
plane (positive shoelace area), so each wall's outward normal is its direction turned by -90°.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import distance_transform_edt

from vpcframe.data.synthetic import network as net
from vpcframe.data.synthetic.facades import Facades, sample_facades
from vpcframe.data.synthetic.presets import WorldPreset
from vpcframe.data.synthetic.raster import Grid, draw_polyline, fill_disc, fill_polygon
from vpcframe.data.synthetic.texture import value_noise

#: Ground materials (values of :attr:`World.ground`).
GRASS, FOOTPATH, ASPHALT, PAVING, WHITE_LINE, YELLOW_LINE, MULCH = range(7)
#: Metres per cell of the ground map.
GROUND_RES_M = 0.25
#: Paint centre dashes and edge lines on the ring road. Off by default: the same markings on
#: every road made pretrained descriptors match "a road" instead of a place (see
#: docs/data_synthetic.md, calibration).
ROAD_MARKINGS = False
_OCCUPANCY_RES_M = 0.5
_MARGIN_M = 70.0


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


@dataclass(frozen=True)
class World:
    """A generated campus.

    Attributes:
        seed, preset: what it was generated from.
        network: the paths (the robot drives on their centre lines).
        buildings, facades, trees, poles: the scene objects.
        grid: geometry of the ground rasters (``GROUND_RES_M`` metres per cell).
        ground: ``grid.shape`` uint8 material (:data:`GRASS`, :data:`FOOTPATH`, ...).
        ground_texture: ``grid.shape`` float32 brightness factor around 1 (fine texture).
        campus_lo, campus_hi: ``(2,)`` bounding box of the path grid.
    """

    seed: int
    preset: WorldPreset
    network: net.PathNetwork
    buildings: Buildings
    facades: Facades
    trees: Trees
    poles: Poles
    grid: Grid
    ground: np.ndarray
    ground_texture: np.ndarray
    campus_lo: np.ndarray
    campus_hi: np.ndarray

    def walls(self) -> Walls:
        """The walls of every building (see :class:`Walls`)."""
        return building_walls(self.buildings)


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


def _signed_area(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _ccw(poly: np.ndarray) -> np.ndarray:
    return poly if _signed_area(poly) > 0 else poly[::-1].copy()


class _DistanceField:
    """Distance (m) to the nearest occupied cell of a boolean raster, looked up at points."""

    def __init__(self, grid: Grid, occupied: np.ndarray) -> None:
        self.grid = grid
        self.dist = distance_transform_edt(~occupied).astype(np.float32) * grid.res

    def at(self, xy: np.ndarray) -> np.ndarray:
        r, c, inside = self.grid.index(np.asarray(xy, dtype=np.float64))
        return np.where(inside, self.dist[r, c], 1e3)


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
    network: net.PathNetwork, path_dist: _DistanceField, rng: np.random.Generator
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


def _outer_buildings(network: net.PathNetwork, path_dist: _DistanceField,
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


def _entrance_walls(polygons: list[np.ndarray], path_dist: _DistanceField) -> np.ndarray:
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


class _TreeSet:
    """Accumulates trees while keeping them apart from each other and from obstacles."""

    def __init__(self, path_dist: _DistanceField, bld_dist: _DistanceField,
                 rng: np.random.Generator) -> None:
        self.path_dist, self.bld_dist, self.rng = path_dist, bld_dist, rng
        self.rows: list[tuple] = []
        self.xy: list[np.ndarray] = []

    def species(self, conifer: bool, street: bool) -> dict:
        r = self.rng
        if conifer:
            crown_r = r.uniform(1.4, 2.4)
            z0 = r.uniform(0.4, 1.0)
            return dict(conifer=True, trunk_r=r.uniform(0.12, 0.2), trunk_h=z0 + 0.5,
                        crown_r=crown_r, crown_z0=z0, crown_z1=z0 + crown_r * r.uniform(2.8, 4.2),
                        street=street)
        crown_r = r.uniform(1.6, 3.0)
        z0 = r.uniform(1.8, 3.0)
        return dict(conifer=False, trunk_r=r.uniform(0.14, 0.3), trunk_h=z0 + crown_r,
                    crown_r=crown_r, crown_z0=z0, crown_z1=z0 + 2 * crown_r * r.uniform(0.8, 1.1),
                    street=street)

    def add(self, p: np.ndarray, spec: dict, min_sep: float) -> bool:
        if self.path_dist.at(p[None])[0] < 1.0:
            return False
        if self.bld_dist.at(p[None])[0] < spec["crown_r"] * 0.8 + 0.3:
            return False
        if self.xy and np.min(np.linalg.norm(np.array(self.xy) - p, axis=1)) < min_sep:
            return False
        self.xy.append(p)
        self.rows.append(spec)
        return True

    def build(self) -> Trees:
        n = len(self.xy)

        def col(key: str, dtype: type = np.float64) -> np.ndarray:
            return np.array([s[key] for s in self.rows], dtype=dtype)

        return Trees(
            xy=np.array(self.xy, dtype=np.float64).reshape(n, 2),
            conifer=col("conifer", bool), trunk_r=col("trunk_r"), trunk_h=col("trunk_h"),
            crown_r=col("crown_r"), crown_z0=col("crown_z0"), crown_z1=col("crown_z1"),
            tone=self.rng.uniform(0.85, 1.15, n), phase=self.rng.uniform(0, 64, n),
            street=col("street", bool),
        )


def _offset_points(line: np.ndarray, step: float, offset: float, start: float,
                   end_margin: float) -> np.ndarray:
    """Points every ``step`` m along ``line``, ``offset`` m to its right, away from its ends."""
    dense = net.resample_polyline(line, 0.25)
    seg = np.linalg.norm(np.diff(dense, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= start + end_margin:
        return np.zeros((0, 2))
    q = np.arange(start, s[-1] - end_margin, step)
    x, y = np.interp(q, s, dense[:, 0]), np.interp(q, s, dense[:, 1])
    tangent = np.gradient(dense, axis=0)
    tx, ty = np.interp(q, s, tangent[:, 0]), np.interp(q, s, tangent[:, 1])
    norm = np.hypot(tx, ty)
    right = np.stack([-ty, tx], axis=1) / norm[:, None]  # right of travel in (x north, y east)
    return np.stack([x, y], axis=1) + offset * right


def _place_trees(network: net.PathNetwork, path_dist: _DistanceField, bld_dist: _DistanceField,
                 lo: np.ndarray, hi: np.ndarray, rng: np.random.Generator) -> Trees:
    trees = _TreeSet(path_dist, bld_dist, rng)
    # Avenues along paths.
    for e, line in enumerate(network.polylines):
        if network.kinds[e] == net.SPUR or rng.random() > 0.3:
            continue
        conifer = rng.random() < 0.2
        spec = trees.species(conifer, street=True)
        spacing = rng.uniform(9.0, 14.0)
        sides = [[1.0], [-1.0], [1.0, -1.0]][int(rng.integers(0, 3))]
        for side in sides:
            offset = side * (network.widths[e] / 2 + rng.uniform(2.0, 3.0))
            for p in _offset_points(line, spacing, offset, start=6.0, end_margin=6.0):
                trees.add(p, dict(spec, crown_r=spec["crown_r"] * rng.uniform(0.9, 1.1)), 4.0)
    # Groves on the open quads, a few trees between buildings.
    for blk in network.blocks:
        c = blk.corners
        n_try = {"quad": 40, "buildings": 6, "parking": 0}[blk.kind]
        n_want = int(rng.integers(6, 14)) if blk.kind == "quad" else 3
        placed = 0
        for _ in range(n_try):
            if placed >= n_want:
                break
            w = rng.dirichlet(np.ones(4))
            p = w @ c
            if trees.add(p, trees.species(rng.random() < 0.3, street=False), 6.0):
                placed += 1
    # A tree line around the campus closes the horizon.
    for dist in (30.0, 38.0):
        a, b = lo - dist, hi + dist
        ring = np.array([[a[0], a[1]], [b[0], a[1]], [b[0], b[1]], [a[0], b[1]], [a[0], a[1]]])
        for p in net.resample_polyline(ring, rng.uniform(5.0, 7.0))[:-1]:
            p = p + rng.uniform(-1.5, 1.5, 2)
            trees.add(p, trees.species(rng.random() < 0.35, street=False), 4.0)
    return trees.build()


def _place_poles(network: net.PathNetwork, trees: Trees, bld_dist: _DistanceField,
                 rng: np.random.Generator) -> Poles:
    palette = np.array([(0.13, 0.13, 0.14), (0.10, 0.24, 0.15), (0.36, 0.36, 0.38),
                        (0.20, 0.22, 0.35)])
    xy, height, colour = [], [], []
    for e, line in enumerate(network.polylines):
        if network.kinds[e] == net.SPUR:
            continue
        c = palette[int(rng.integers(0, len(palette)))]
        h = rng.uniform(4.0, 6.0)
        side = rng.choice([-1.0, 1.0])
        pts = _offset_points(line, rng.uniform(20.0, 30.0), side * (network.widths[e] / 2 + 0.6),
                             start=rng.uniform(5.0, 12.0), end_margin=5.0)
        for p in pts:
            if bld_dist.at(p[None])[0] < 1.0:
                continue
            if len(trees) and np.min(np.linalg.norm(trees.xy - p, axis=1)) < 1.5:
                continue
            xy.append(p)
            height.append(h)
            colour.append(c)
    for blk in network.blocks:
        if blk.kind != "parking":
            continue
        centre = blk.corners.mean(axis=0)
        for dx in (-12.0, 0.0, 12.0):
            for dy in (-8.0, 8.0):
                xy.append(centre + np.array([dx, dy]))
                height.append(7.0)
                colour.append(palette[2])
    n = len(xy)
    return Poles(
        xy=np.array(xy, dtype=np.float64).reshape(n, 2), height=np.array(height),
        radius=np.full(n, 0.08), head_r=np.full(n, 0.28),
        colour=np.array(colour, dtype=np.float64).reshape(n, 3),
    )


def _parking_lines(blk: net.Block) -> tuple[np.ndarray, list[np.ndarray]]:
    """Asphalt polygon of a parking block and its painted stall lines (polylines)."""
    c = blk.corners
    centre = c.mean(axis=0)
    lot = centre + 0.72 * (c - centre)
    e1 = (c[1] - c[0]) + (c[2] - c[3])
    e1 /= np.linalg.norm(e1)
    e2 = np.array([-e1[1], e1[0]])
    a = (lot - centre) @ e1
    b = (lot - centre) @ e2
    a_lo, a_hi = np.sort(a)[1] + 1.0, np.sort(a)[2] - 1.0
    b_lo, b_hi = np.sort(b)[1] + 1.0, np.sort(b)[2] - 1.0
    lines = []
    for along in np.arange(a_lo, a_hi, 2.7):
        for b0, b1 in ((b_lo, b_lo + 5.0), (b_hi - 5.0, b_hi), (-5.0, 5.0)):
            lines.append(centre + np.array([[along, b0], [along, b1]]) @ np.stack([e1, e2]))
    return lot, lines


def _ground(network: net.PathNetwork, buildings: Buildings, trees: Trees, grid: Grid,
            rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    g = np.full(grid.shape, GRASS, dtype=np.uint8)
    for blk in network.blocks:
        if blk.kind == "parking":
            lot, lines = _parking_lines(blk)
            fill_polygon(grid, g, lot, ASPHALT)
            for line in lines:
                draw_polyline(grid, g, line, 0.08, WHITE_LINE)
    for poly, wall in zip(buildings.polygons, buildings.entrance_wall):
        closed = np.concatenate([poly, poly[:1]])
        draw_polyline(grid, g, closed, 1.6, PAVING)
        fill_polygon(grid, g, poly, PAVING)
        # A walkway from the entrance straight out to the nearest path.
        a, b = poly[wall], poly[(wall + 1) % len(poly)]
        d = b - a
        normal = np.array([d[1], -d[0]]) / np.linalg.norm(d)
        mid = 0.5 * (a + b)
        draw_polyline(grid, g, np.stack([mid, mid + 12.0 * normal]), 1.3, PAVING)
    for e, line in enumerate(network.polylines):
        kind = network.kinds[e]
        half = network.widths[e] / 2
        draw_polyline(grid, g, line, half, ASPHALT if kind == net.ROAD else FOOTPATH)
        if kind == net.SPUR:
            fill_disc(grid, g, line[-1], 5.0, PAVING)
    for e, line in enumerate(network.polylines):
        if network.kinds[e] != net.ROAD or not ROAD_MARKINGS:
            continue
        pts = net.resample_polyline(line, 3.0)
        for k in range(0, len(pts) - 1, 2):
            draw_polyline(grid, g, pts[k:k + 2], 0.1, YELLOW_LINE)
        d = line[-1] - line[0]
        normal = np.array([d[1], -d[0]]) / np.linalg.norm(d)
        for side in (-1.0, 1.0):
            edge = line + side * (network.widths[e] / 2 - 0.4) * normal
            draw_polyline(grid, g, edge, 0.08, WHITE_LINE, where=g == ASPHALT)
    for p, street in zip(trees.xy, trees.street):
        if street:
            fill_disc(grid, g, p, 1.0, MULCH)
    fine = rng.normal(0.0, 1.0, grid.shape).astype(np.float32)
    blotch = value_noise(rng, 512, octaves=5)
    rows = np.arange(grid.shape[0]) % 512
    cols = np.arange(grid.shape[1]) % 512
    texture = 1.0 + 0.03 * fine + 0.16 * (blotch[rows][:, cols] - 0.5) * (g == GRASS)
    return g, texture.astype(np.float32)


def generate_world(preset: WorldPreset, seed: int) -> World:
    """Generate the campus of ``preset`` for ``seed`` (deterministic).

    Each stage (network, buildings, facades, trees, poles, ground) draws from its own random
    stream, so changing one stage does not reshuffle the others.
    """
    streams = [np.random.default_rng([int(seed), k]) for k in range(6)]
    network = net.make_network(preset, streams[0])
    lo, hi = network.nodes.min(axis=0), network.nodes.max(axis=0)
    occ_grid = Grid.covering(lo - _MARGIN_M, hi + _MARGIN_M, _OCCUPANCY_RES_M)
    path_mask = np.zeros(occ_grid.shape, dtype=bool)
    for e, line in enumerate(network.polylines):
        draw_polyline(occ_grid, path_mask, line, network.widths[e] / 2, True)
        if network.kinds[e] == net.SPUR:
            fill_disc(occ_grid, path_mask, line[-1], 5.0, True)
    path_dist = _DistanceField(occ_grid, path_mask)

    polygons, parts = _place_buildings(network, path_dist, streams[1])
    outer, outer_parts = _outer_buildings(network, path_dist, polygons, streams[1])
    polygons, parts = polygons + outer, parts + outer_parts
    rng = streams[1]
    floor_h = rng.uniform(3.2, 4.0, len(polygons))
    floors = rng.choice([2, 3, 4, 5, 6], size=len(polygons), p=[0.15, 0.3, 0.3, 0.15, 0.1])
    floors = np.where(rng.random(len(polygons)) < 0.08, rng.integers(8, 12, len(polygons)), floors)
    heights = floors * floor_h + rng.uniform(0.4, 1.0, len(polygons))
    buildings = Buildings(
        polygons=tuple(polygons), parts=tuple(tuple(p) for p in parts),
        heights=heights, floor_h=floor_h,
        entrance_wall=_entrance_walls(polygons, path_dist),
    )
    wall_lengths = [np.linalg.norm(np.roll(p, -1, axis=0) - p, axis=1) for p in polygons]
    facades = sample_facades(heights, floor_h, wall_lengths, buildings.entrance_wall, streams[2])

    bld_mask = np.zeros(occ_grid.shape, dtype=bool)
    for poly in polygons:
        fill_polygon(occ_grid, bld_mask, poly, True)
    bld_dist = _DistanceField(occ_grid, bld_mask)
    trees = _place_trees(network, path_dist, bld_dist, lo, hi, streams[3])
    poles = _place_poles(network, trees, bld_dist, streams[4])

    grid = Grid.covering(lo - _MARGIN_M, hi + _MARGIN_M, GROUND_RES_M)
    ground, texture = _ground(network, buildings, trees, grid, streams[5])
    return World(
        seed=int(seed), preset=preset, network=network, buildings=buildings, facades=facades,
        trees=trees, poles=poles, grid=grid, ground=ground, ground_texture=texture,
        campus_lo=lo, campus_hi=hi,
    )
