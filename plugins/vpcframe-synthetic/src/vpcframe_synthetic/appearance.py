"""Per-session appearance: everything the renderer needs that depends on the weather.

Built once per (world, weather): wall lighting, object colours, the ground colour map with
baked sun shadows (as a mip pyramid against aliasing), and the sky panorama.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull

from vpcframe_synthetic.ground import (
    ASPHALT,
    FOOTPATH,
    GRASS,
    MULCH,
    PAVING,
    WHITE_LINE,
    YELLOW_LINE,
)
from vpcframe_synthetic.raster import fill_disc, fill_polygon
from vpcframe_synthetic.scene import BARK, CONIFER, CROWN, LAMP, POLE, Scene
from vpcframe_synthetic.texture import value_noise
from vpcframe_synthetic.weather import Weather
from vpcframe_synthetic.world import World

#: Levels of the ground mip pyramid (level k has cells ``GROUND_RES_M * 2**k``).
N_GROUND_LEVELS = 5
SKY_AZ_BINS, SKY_EL_BINS = 1024, 96
_LINE_WHITE = (0.86, 0.86, 0.84)
_LINE_YELLOW = (0.82, 0.68, 0.18)
_MULCH = (0.34, 0.26, 0.19)


@dataclass(frozen=True)
class Appearance:
    """Weather-dependent assets of one session.

    Attributes:
        weather: the weather they were made for.
        sun: ``(3,)`` unit vector towards the sun, ``(x north, y east, z up)``.
        wall_light: ``(S,)`` float32 light on each wall (ambient + sun by orientation).
        round_colour: ``(R, 3)`` float32 base colour of each round object.
        round_density: ``(R,)`` float32 share of a crown's silhouette that is opaque
            (bare trees let the background through their branches; 1 for solids).
        ground_levels: ``N_GROUND_LEVELS`` uint8 ``(rows_k, cols_k, 3)`` lit ground colours.
        ground_far: ``(3,)`` float32 colour of the ground outside the map.
        sky: ``(SKY_EL_BINS, SKY_AZ_BINS, 3)`` float32 sky colour by elevation (0..90°) and
            azimuth (0..360°, 0 = north).
        crown_noise: ``(64, 64)`` float32 in [0, 1] tileable texture of crowns in leaf.
        twig_noise: ``(64, 64)`` float32 in [0, 1] finer texture of bare crowns.
    """

    weather: Weather
    sun: np.ndarray
    wall_light: np.ndarray
    round_colour: np.ndarray
    round_density: np.ndarray
    ground_levels: tuple[np.ndarray, ...]
    ground_far: np.ndarray
    sky: np.ndarray
    crown_noise: np.ndarray
    twig_noise: np.ndarray


def sun_vector(weather: Weather) -> np.ndarray:
    """Unit vector towards the sun (x north, y east, z up)."""
    az, el = math.radians(weather.sun_azimuth_deg), math.radians(weather.sun_elevation_deg)
    return np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])


def _shadow_mask(world: World, sun: np.ndarray) -> np.ndarray:
    """Cells of the ground grid in the shadow of a building or a tree crown."""
    grid = world.grid
    mask = np.zeros(grid.shape, dtype=bool)
    away = -sun[:2] / max(sun[2], 0.05)  # ground offset per metre of height
    for parts, h in zip(world.buildings.parts, world.buildings.heights):
        for part in parts:
            pts = np.concatenate([part, part + away * h])
            hull = pts[ConvexHull(pts).vertices]
            fill_polygon(grid, mask, hull, True)
    t = world.trees
    for xy, r, z0, z1 in zip(t.xy, t.crown_r, t.crown_z0, t.crown_z1):
        fill_disc(grid, mask, xy + away * (0.5 * (z0 + z1)), r * 0.9, True)
    return mask


def _ground_levels(world: World, weather: Weather, sun: np.ndarray) -> tuple[np.ndarray, ...]:
    palette = np.zeros((7, 3), dtype=np.float32)
    palette[GRASS] = weather.grass_colour
    palette[FOOTPATH] = weather.path_colour
    palette[ASPHALT] = weather.asphalt_colour
    palette[PAVING] = weather.paving_colour
    palette[WHITE_LINE] = _LINE_WHITE
    palette[YELLOW_LINE] = _LINE_YELLOW
    palette[MULCH] = _MULCH
    lit = weather.ambient + weather.sun_strength * max(sun[2], 0.0)
    light = np.full(world.grid.shape, lit, dtype=np.float32)
    if weather.shadows:
        light[_shadow_mask(world, sun)] = weather.ambient + 0.15
    level = palette[world.ground] * (world.ground_texture * light)[..., None]
    levels = [np.clip(level * 255.0 + 0.5, 0, 255).astype(np.uint8)]
    for _ in range(1, N_GROUND_LEVELS):
        r, c = (level.shape[0] // 2) * 2, (level.shape[1] // 2) * 2
        level = level[:r, :c].reshape(r // 2, 2, c // 2, 2, 3).mean(axis=(1, 3))
        levels.append(np.clip(level * 255.0 + 0.5, 0, 255).astype(np.uint8))
    return tuple(levels)


def _sky(weather: Weather, sun: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    el = (np.arange(SKY_EL_BINS) + 0.5) / SKY_EL_BINS * (math.pi / 2)
    az = (np.arange(SKY_AZ_BINS) + 0.5) / SKY_AZ_BINS * (2 * math.pi)
    t = (el / (math.pi / 2)) ** 0.55
    zen, hor = np.array(weather.sky_zenith), np.array(weather.sky_horizon)
    base = hor[None, :] + (zen - hor)[None, :] * t[:, None]
    sky = np.repeat(base[:, None, :], SKY_AZ_BINS, axis=1)
    noise = value_noise(rng, 256, octaves=5)
    rows = (np.arange(SKY_EL_BINS) * 256 // SKY_EL_BINS) % 256
    cols = (np.arange(SKY_AZ_BINS) * 256 // SKY_AZ_BINS) % 256
    n = noise[rows][:, cols]
    cover = weather.cloud_cover
    if cover >= 0.99:  # overcast: a soft, slightly darker texture everywhere
        amount = 0.75 + 0.25 * n
        cloud = np.array(weather.cloud_colour) * (0.9 + 0.2 * n)[..., None]
    else:
        lo = 1.0 - cover
        amount = np.clip((n - lo) / 0.18, 0.0, 1.0)
        cloud = np.array(weather.cloud_colour) * (0.92 + 0.1 * n)[..., None]
    amount = amount * (0.6 + 0.4 * np.clip(el / 0.3, 0, 1))[:, None]  # thinner at the horizon
    sky = sky * (1 - amount[..., None]) + cloud * amount[..., None]
    dirs = np.stack([np.cos(el)[:, None] * np.cos(az)[None, :],
                     np.cos(el)[:, None] * np.sin(az)[None, :],
                     np.repeat(np.sin(el)[:, None], SKY_AZ_BINS, axis=1)], axis=-1)
    ang = np.arccos(np.clip(dirs @ sun, -1, 1))
    glow = weather.sun_strength * (1 - cover) * (0.5 * np.exp(-ang / 0.25) + (ang < 0.035))
    sky = sky + glow[..., None] * np.array([1.0, 0.95, 0.85])
    return np.clip(sky, 0, 1).astype(np.float32)


def make_appearance(world: World, scene: Scene, weather: Weather) -> Appearance:
    """Build the assets of ``weather`` for ``world`` (deterministic)."""
    sun = sun_vector(weather)
    walls = scene.walls
    facing = np.clip(walls.normal @ sun[:2], 0.0, None)
    wall_light = weather.ambient + weather.sun_strength * facing
    # Overcast light is not perfectly even either: a faint orientation dependence.
    wall_light = wall_light + 0.04 * (walls.normal @ np.array([0.6, -0.8]))
    r = scene.rounds
    colour = np.zeros((len(r), 3), dtype=np.float32)
    branch, leaf = np.array(weather.branch_colour), np.array(weather.leaf_colour)
    crown = branch + (leaf - branch) * weather.foliage
    colour[r.material == BARK] = branch
    colour[r.material == CROWN] = crown
    colour[r.material == CONIFER] = weather.conifer_colour
    colour *= r.tone[:, None]
    solid = (r.material == POLE) | (r.material == LAMP)
    colour[solid] = r.colour[solid]
    density = np.ones(len(r), dtype=np.float32)
    density[r.material == CROWN] = 0.5 + 0.36 * weather.foliage
    density[r.material == CONIFER] = 0.92
    rng = np.random.default_rng([world.seed, 99])
    grass = np.array(weather.grass_colour) * (weather.ambient + weather.sun_strength * sun[2])
    return Appearance(
        weather=weather, sun=sun, wall_light=wall_light.astype(np.float32),
        round_colour=np.clip(colour, 0, 1), round_density=density,
        ground_levels=_ground_levels(world, weather, sun), ground_far=grass.astype(np.float32),
        sky=_sky(weather, sun, np.random.default_rng([world.seed, 98])),
        crown_noise=value_noise(rng, 64, octaves=4),
        twig_noise=value_noise(rng, 64, octaves=2, base_cells=32),
    )
