"""The generated campus: deterministic, a connected path network with loops, buildings off
the paths, distinct facades, trees and lamp posts."""

from __future__ import annotations

import numpy as np
import pytest
from synthetic_helpers import world
from vpcframe_synthetic import ground as M
from vpcframe_synthetic.network import resample_polyline
from vpcframe_synthetic.presets import PRESETS
from vpcframe_synthetic.world import generate_world


def test_same_seed_same_world_other_seed_other_world():
    a = generate_world(PRESETS["tiny"], 3)
    b = generate_world(PRESETS["tiny"], 3)
    c = generate_world(PRESETS["tiny"], 4)
    assert len(a.buildings) == len(b.buildings)
    for pa, pb in zip(a.buildings.polygons, b.buildings.polygons):
        np.testing.assert_array_equal(pa, pb)
    np.testing.assert_array_equal(a.trees.xy, b.trees.xy)
    np.testing.assert_array_equal(a.ground, b.ground)
    assert not np.array_equal(a.network.nodes[: len(c.network.nodes)],
                              c.network.nodes[: len(a.network.nodes)])


@pytest.mark.parametrize("preset", ["tiny", "default"])
def test_network_is_connected_with_loops_and_dead_ends(preset):
    net = world(preset).network
    incident = net.incident()
    seen, stack = {0}, [0]
    while stack:
        for _, m in incident[stack.pop()]:
            if m not in seen:
                seen.add(m)
                stack.append(m)
    assert len(seen) == len(net.nodes)
    # Cycles: a connected graph with E >= V has at least E - V + 1 independent loops.
    assert len(net.edges) - len(net.nodes) + 1 >= 2
    assert any(len(x) == 1 for x in incident)  # a dead-end spur (out-and-back)


@pytest.mark.parametrize("preset", ["tiny", "default"])
def test_buildings_stand_off_the_paths_and_are_ccw(preset):
    w = world(preset)
    assert len(w.buildings) >= 5
    for poly, h in zip(w.buildings.polygons, w.buildings.heights):
        x, y = poly[:, 0], poly[:, 1]
        assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 20.0  # CCW, not tiny
        assert 5.0 < h < 60.0
    # No path centre line runs through a building.
    from matplotlib.path import Path as MplPath
    pts = np.concatenate([resample_polyline(p, 0.5) for p in w.network.polylines])
    for poly in w.buildings.polygons:
        assert not MplPath(poly).contains_points(pts).any()


def test_walls_face_outwards():
    w = world()
    walls = w.walls()
    for b, poly in enumerate(w.buildings.polygons):
        mine = walls.building == b
        mid = 0.5 * (walls.p[mine] + walls.q[mine])
        outward = mid + 0.1 * walls.normal[mine]
        from matplotlib.path import Path as MplPath
        assert not MplPath(poly).contains_points(outward).any()
        assert MplPath(poly).contains_points(mid - 0.1 * walls.normal[mine]).all()


def test_facades_are_distinct_per_building():
    w = world("default")
    f = w.facades
    n = len(f.base)
    # Colour, window grid and sign: pairs of buildings differ in at least one of them.
    sig = np.column_stack([np.round(f.base, 2), np.round(f.win_period, 1),
                           np.round(f.feature_w, 1), f.material])
    assert len({tuple(r) for r in sig}) == n
    assert len(set(f.names)) >= n - 1
    assert (f.decal_nchars[:, 0] > 0).all()  # every building has a sign with letters


def test_trees_poles_and_ground_materials():
    w = world("default")
    assert len(w.trees) > 50 and w.trees.conifer.any() and (~w.trees.conifer).any()
    assert (w.trees.crown_z1 > w.trees.crown_z0).all()
    assert len(w.poles) > 5
    materials = set(np.unique(w.ground).tolist())
    assert {M.GRASS, M.FOOTPATH, M.ASPHALT, M.PAVING} <= materials
    # Ground material under the path centre lines is a path surface.
    r, c, inside = w.grid.index(np.concatenate(w.network.polylines))
    assert inside.all()
    assert np.isin(w.ground[r, c], [M.FOOTPATH, M.ASPHALT, M.PAVING]).mean() > 0.95
