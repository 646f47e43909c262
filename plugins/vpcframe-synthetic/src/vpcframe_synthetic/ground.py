"""The ground map: a raster of materials (grass, footpaths, asphalt, paving, painted lines,
mulch) under the campus, and its fine brightness texture."""

from __future__ import annotations

import numpy as np

from vpcframe_synthetic import network as net
from vpcframe_synthetic.objects import Buildings, Trees
from vpcframe_synthetic.raster import Grid, draw_polyline, fill_disc, fill_polygon
from vpcframe_synthetic.texture import value_noise

#: Ground materials (values of :attr:`vpcframe_synthetic.world.World.ground`).
GRASS, FOOTPATH, ASPHALT, PAVING, WHITE_LINE, YELLOW_LINE, MULCH = range(7)
#: Metres per cell of the ground map.
GROUND_RES_M = 0.25
#: Paint centre dashes and edge lines on the ring road. Off by default: the same markings on
#: every road made pretrained descriptors match "a road" instead of a place (see
#: docs/data_synthetic.md, calibration).
ROAD_MARKINGS = False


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


def ground_map(network: net.PathNetwork, buildings: Buildings, trees: Trees, grid: Grid,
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
