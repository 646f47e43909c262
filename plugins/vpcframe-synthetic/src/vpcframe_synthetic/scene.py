"""The world compiled into the flat arrays the ray caster intersects.

Two primitive kinds: wall segments (building walls, standing on the ground) and *round*
objects: vertical solids of revolution seen from the side (trunks and poles as cylinders,
deciduous crowns and lamp heads as ellipsoids, conifer crowns as cones).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vpcframe_synthetic.objects import Walls
from vpcframe_synthetic.world import World

#: Shapes of round objects.
CYLINDER, ELLIPSOID, CONE = 0, 1, 2
#: Materials of round objects.
BARK, CROWN, CONIFER, POLE, LAMP = 0, 1, 2, 3, 4


@dataclass(frozen=True)
class RoundObjects:
    """R round objects (all ``(R,)`` unless noted; metres).

    ``centre`` ``(R, 2)``; ``radius``; vertical extent ``z0..z1``; ``shape`` (:data:`CYLINDER`,
    :data:`ELLIPSOID`, :data:`CONE`); ``material`` (:data:`BARK`, ...); ``min_px`` whether the
    object is widened to at least ~1 pixel (thin poles must not flicker); ``tone`` colour
    factor; ``phase`` texture offset; ``colour`` ``(R, 3)`` own colour (poles).
    """

    centre: np.ndarray
    radius: np.ndarray
    z0: np.ndarray
    z1: np.ndarray
    shape: np.ndarray
    material: np.ndarray
    min_px: np.ndarray
    tone: np.ndarray
    phase: np.ndarray
    colour: np.ndarray

    def __len__(self) -> int:
        return len(self.radius)


@dataclass(frozen=True)
class Scene:
    """What the renderer intersects: the world's walls and round objects."""

    walls: Walls
    rounds: RoundObjects


def compile_scene(world: World) -> Scene:
    """Flatten ``world`` into walls and round objects."""
    t, p = world.trees, world.poles
    nt, npl = len(t), len(p)
    crown_shape = np.where(t.conifer, CONE, ELLIPSOID)
    crown_mat = np.where(t.conifer, CONIFER, CROWN)
    zeros_t, zeros_p = np.zeros(nt), np.zeros(npl)
    grey = np.tile([0.3, 0.3, 0.3], (nt, 1))
    parts = [
        # trunks
        (t.xy, t.trunk_r, zeros_t, t.trunk_h, np.full(nt, CYLINDER), np.full(nt, BARK),
         np.ones(nt, bool), t.tone, t.phase, grey),
        # crowns
        (t.xy, t.crown_r, t.crown_z0, t.crown_z1, crown_shape, crown_mat, np.zeros(nt, bool),
         t.tone, t.phase, grey),
        # lamp posts and their heads
        (p.xy, p.radius, zeros_p, p.height, np.full(npl, CYLINDER), np.full(npl, POLE),
         np.ones(npl, bool), np.ones(npl), zeros_p, p.colour),
        (p.xy, p.head_r, p.height - 0.12, p.height + 0.18, np.full(npl, ELLIPSOID),
         np.full(npl, LAMP), np.ones(npl, bool), np.ones(npl), zeros_p, p.colour),
    ]
    cols = list(zip(*parts))
    cat = [np.concatenate(c) for c in cols]
    rounds = RoundObjects(
        centre=cat[0].reshape(-1, 2).astype(np.float64), radius=cat[1].astype(np.float64),
        z0=cat[2].astype(np.float64), z1=cat[3].astype(np.float64),
        shape=cat[4].astype(np.int64), material=cat[5].astype(np.int64),
        min_px=cat[6].astype(bool), tone=cat[7].astype(np.float32),
        phase=cat[8].astype(np.float32), colour=cat[9].reshape(-1, 3).astype(np.float32),
    )
    return Scene(walls=world.walls(), rounds=rounds)
