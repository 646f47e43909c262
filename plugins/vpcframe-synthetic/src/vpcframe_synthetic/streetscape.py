"""Trees (avenues along paths, groves on the quads, a tree line closing the horizon) and lamp
posts (along paths and on the parking lots), kept clear of paths, buildings and each other."""

from __future__ import annotations

import numpy as np

from vpcframe_synthetic import network as net
from vpcframe_synthetic.objects import Poles, Trees
from vpcframe_synthetic.raster import DistanceField


class _TreeSet:
    """Accumulates trees while keeping them apart from each other and from obstacles."""

    def __init__(self, path_dist: DistanceField, bld_dist: DistanceField,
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


def place_trees(network: net.PathNetwork, path_dist: DistanceField, bld_dist: DistanceField,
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


def place_poles(network: net.PathNetwork, trees: Trees, bld_dist: DistanceField,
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
