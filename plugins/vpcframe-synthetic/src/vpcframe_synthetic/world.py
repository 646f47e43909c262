"""The procedural campus: path network, buildings with facades, trees, lamp posts and the
ground map. :func:`generate_world` is deterministic for ``(preset, seed)``.

Metres, ``x`` north, ``y`` east. Each part is made by its own module: the paths by
:mod:`~vpcframe_synthetic.network`, the buildings by
:mod:`~vpcframe_synthetic.buildings` (their facades by
:mod:`~vpcframe_synthetic.facades`), trees and lamp posts by
:mod:`~vpcframe_synthetic.streetscape`, the ground map by
:mod:`~vpcframe_synthetic.ground`; the object arrays are defined in
:mod:`~vpcframe_synthetic.objects`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vpcframe_synthetic import network as net
from vpcframe_synthetic.buildings import make_buildings
from vpcframe_synthetic.facades import Facades, sample_facades
from vpcframe_synthetic.ground import GROUND_RES_M, ground_map
from vpcframe_synthetic.objects import Buildings, Poles, Trees, Walls, building_walls
from vpcframe_synthetic.presets import WorldPreset
from vpcframe_synthetic.raster import DistanceField, Grid, draw_polyline, fill_disc, fill_polygon
from vpcframe_synthetic.streetscape import place_poles, place_trees

_OCCUPANCY_RES_M = 0.5
_MARGIN_M = 70.0


@dataclass(frozen=True)
class World:
    """A generated campus.

    Attributes:
        seed, preset: what it was generated from.
        network: the paths (the robot drives on their centre lines).
        buildings, facades, trees, poles: the scene objects.
        grid: geometry of the ground rasters (``GROUND_RES_M`` metres per cell).
        ground: ``grid.shape`` uint8 material (:data:`~vpcframe_synthetic.ground.GRASS`, ...).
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
    path_dist = DistanceField(occ_grid, path_mask)

    buildings = make_buildings(network, path_dist, streams[1])
    wall_lengths = [np.linalg.norm(np.roll(p, -1, axis=0) - p, axis=1) for p in buildings.polygons]
    facades = sample_facades(buildings.heights, buildings.floor_h, wall_lengths,
                             buildings.entrance_wall, streams[2])

    bld_mask = np.zeros(occ_grid.shape, dtype=bool)
    for poly in buildings.polygons:
        fill_polygon(occ_grid, bld_mask, poly, True)
    bld_dist = DistanceField(occ_grid, bld_mask)
    trees = place_trees(network, path_dist, bld_dist, lo, hi, streams[3])
    poles = place_poles(network, trees, bld_dist, streams[4])

    grid = Grid.covering(lo - _MARGIN_M, hi + _MARGIN_M, GROUND_RES_M)
    ground, texture = ground_map(network, buildings, trees, grid, streams[5])
    return World(
        seed=int(seed), preset=preset, network=network, buildings=buildings, facades=facades,
        trees=trees, poles=poles, grid=grid, ground=ground, ground_texture=texture,
        campus_lo=lo, campus_hi=hi,
    )
