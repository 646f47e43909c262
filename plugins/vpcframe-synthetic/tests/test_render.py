"""The ray caster: determinism, weather, geometry conventions, place similarity."""

from __future__ import annotations

import numpy as np
import pytest
from synthetic_helpers import only_buildings, world
from vpcframe_synthetic.camera import Camera
from vpcframe_synthetic.render import Renderer
from vpcframe_synthetic.weather import WEATHERS


def _poses(w, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    pts, _ = w.network.sample_points(1.0)
    rng = np.random.default_rng(seed)
    return pts[rng.integers(0, len(pts), n)], rng.uniform(-np.pi, np.pi, n)


def test_same_pose_and_seed_give_identical_bytes():
    w = world()
    xy, yaw = _poses(w, 4, seed=1)
    a = Renderer(w, WEATHERS["cloudy_bare"], Camera())
    b = Renderer(w, WEATHERS["cloudy_bare"], Camera())
    for (x, y), h in zip(xy, yaw):
        img = a.render(x, y, h, seed=[0, 7])
        assert img.dtype == np.uint8 and img.shape == (128, 128, 3)
        assert img.tobytes() == b.render(x, y, h, seed=[0, 7]).tobytes()
    # The seed drives the sensor noise only: another seed changes pixels, a little.
    other = a.render(xy[0, 0], xy[0, 1], yaw[0], seed=[0, 8]).astype(int)
    same = a.render(xy[0, 0], xy[0, 1], yaw[0], seed=[0, 7]).astype(int)
    assert 0 < np.abs(other - same).mean() < 12


@pytest.mark.parametrize("size", [(96, 64), (40, 72)])
def test_resolution_is_configurable(size):
    w, h = size
    img = Renderer(world(), WEATHERS["sunny_foliage"], Camera(width=w, height=h)).render(
        10.0, 5.0, 0.3, seed=0)
    assert img.shape == (h, w, 3)


def test_weathers_look_different_at_the_same_pose():
    w = world()
    xy, yaw = _poses(w, 6, seed=2)
    cloudy = Renderer(w, WEATHERS["cloudy_bare"], Camera())
    sunny = Renderer(w, WEATHERS["sunny_foliage"], Camera())
    diffs = []
    for (x, y), h in zip(xy, yaw):
        a = cloudy.render(x, y, h, seed=0).astype(float)
        b = sunny.render(x, y, h, seed=0).astype(float)
        diffs.append(np.abs(a - b).mean())
        # Saturation: the sunny session is far more colourful than the overcast one.
        assert (b.max(axis=2) - b.min(axis=2)).mean() > 1.3 * (a.max(axis=2) - a.min(axis=2)).mean()
    assert min(diffs) > 8.0 and np.mean(diffs) > 15.0
    # The sky: blue in one, grey in the other (an empty campus shows only sky up there).
    empty = only_buildings(w, [])
    top = slice(0, 20)
    a = Renderer(empty, WEATHERS["cloudy_bare"], Camera()).render(0.0, 0.0, 1.0, seed=0)[top]
    b = Renderer(empty, WEATHERS["sunny_foliage"], Camera()).render(0.0, 0.0, 1.0, seed=0)[top]
    a, b = a.astype(float), b.astype(float)
    assert (b[..., 2] - b[..., 0]).mean() > (a[..., 2] - a[..., 0]).mean() + 40


def test_nearby_poses_look_more_alike_than_far_ones():
    w = world("default")
    r = Renderer(w, WEATHERS["cloudy_bare"], Camera())
    xy, yaw = _poses(w, 10, seed=3)
    near_d, far_d = [], []
    for k, ((x, y), h) in enumerate(zip(xy, yaw)):
        ref = r.render(x, y, h, seed=k).astype(float)
        step = 0.5 * np.array([np.cos(h), np.sin(h)])
        near = r.render(x + step[0], y + step[1], h + 0.02, seed=k + 100).astype(float)
        j = (k + 5) % len(xy)  # another random place on the campus
        far = r.render(xy[j, 0], xy[j, 1], yaw[j], seed=k + 200).astype(float)
        near_d.append(np.abs(ref - near).mean())
        far_d.append(np.abs(ref - far).mean())
    near_d, far_d = np.array(near_d), np.array(far_d)
    assert np.mean(near_d) < 0.6 * np.mean(far_d)
    assert np.mean(near_d < far_d) >= 0.8


def _wall_columns(r: Renderer, x: float, y: float, yaw: float) -> np.ndarray:
    """Columns whose horizon pixel shows a wall (differs from the empty-world render)."""
    lin = r.render_linear(x, y, yaw)
    empty = Renderer(only_buildings(r.world, []), r.weather, r.camera).render_linear(x, y, yaw)
    row = int(r.camera.horizon * r.camera.height) - 3  # just above the horizon
    return np.nonzero(np.abs(lin[row] - empty[row]).sum(axis=1) > 0.02)[0]


def test_image_right_is_east_when_facing_north():
    """Poses are x north, y east; facing north (yaw 0), a building east of the camera
    appears in the right half of the image, and west of it in the left half."""
    w = world()
    b = int(np.argmax([np.ptp(p[:, 0]) for p in w.buildings.polygons]))  # a long building
    one = only_buildings(w, [b])
    poly = one.buildings.polygons[0]
    r = Renderer(one, WEATHERS["cloudy_bare"], Camera())
    x = float(poly[:, 0].min() - 4.0)  # south of the building, looking north
    east_of = float(poly[:, 1].max() + 2.0)
    west_of = float(poly[:, 1].min() - 2.0)
    cols = _wall_columns(r, x, west_of, 0.0)  # building to the east: right side
    assert len(cols) > 5 and cols.min() >= r.camera.width // 2 - 2
    cols = _wall_columns(r, x, east_of, 0.0)  # building to the west: left side
    assert len(cols) > 5 and cols.max() <= r.camera.width // 2 + 2
    # Facing south (yaw pi) from the north side mirrors it.
    x_north = float(poly[:, 0].max() + 4.0)
    cols = _wall_columns(r, x_north, west_of, np.pi)
    assert len(cols) > 5 and cols.max() <= r.camera.width // 2 + 2


def test_a_wall_nearer_than_another_hides_it():
    """Perspective: a nearer wall spans more rows than the same wall seen from farther."""
    w = world()
    b = int(np.argmax(w.buildings.heights))
    one = only_buildings(w, [b])
    poly = one.buildings.polygons[0]
    r = Renderer(one, WEATHERS["cloudy_bare"], Camera())
    cx, cy = poly.mean(axis=0)
    x0 = float(poly[:, 0].min())
    extents = []
    for dist in (6.0, 18.0):
        lin = r.render_linear(x0 - dist, cy, 0.0)
        empty = Renderer(only_buildings(w, []), r.weather, r.camera).render_linear(x0 - dist, cy, 0.0)
        col = r.camera.width // 2
        rows = np.nonzero(np.abs(lin[:, col] - empty[:, col]).sum(axis=1) > 0.02)[0]
        extents.append(len(rows))
    assert extents[0] > extents[1] > 0


def _facing_entrance_sign(w, b: int, distance: float = 6.0) -> tuple[float, float, float]:
    """A pose ``distance`` m in front of building ``b``'s entrance sign, looking at it."""
    poly = w.buildings.polygons[b]
    k = int(w.buildings.entrance_wall[b])
    p0, p1 = poly[k], poly[(k + 1) % len(poly)]
    along = (p1 - p0) / np.linalg.norm(p1 - p0)
    outward = np.array([along[1], -along[0]])
    wall_start = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.roll(poly, -1, 0) - poly, axis=1))])[k]
    centre = p0 + along * (0.5 * (w.facades.decal_u0[b, 0] + w.facades.decal_u1[b, 0]) - wall_start)
    x, y = centre + outward * distance
    return float(x), float(y), float(np.arctan2(-outward[1], -outward[0]))


def test_sign_letters_are_pillows_glyphs_reading_left_to_right():
    """The ink the text adds to a sign seen head-on, column by column, follows the sign's name
    in Pillow's default font from left to right (not mirrored)."""
    import dataclasses

    from PIL import Image, ImageDraw, ImageFont
    from vpcframe_synthetic import font

    letter = np.zeros((20, 12), bool)
    image = Image.new("1", letter.shape[::-1], 0)
    ImageDraw.Draw(image).text((0, 0), "E", fill=1, font=ImageFont.load_default_imagefont())
    drawn = np.array(image, bool)
    glyph = font.GLYPHS[font.CHARSET.index("E")]
    assert glyph.sum() == drawn.sum() > 0  # the table is Pillow's glyph, cropped

    w = only_buildings(world(), [0])
    camera = Camera(width=320, height=240)
    pose = _facing_entrance_sign(w, 0)
    plain = dataclasses.replace(w, facades=dataclasses.replace(
        w.facades, decal_nchars=np.zeros_like(w.facades.decal_nchars)))
    with_text = Renderer(w, WEATHERS["cloudy_bare"], camera).render(*pose, seed=0).astype(int)
    without = Renderer(plain, WEATHERS["cloudy_bare"], camera).render(*pose, seed=0).astype(int)
    ink = np.abs(with_text - without).sum(axis=2) > 60
    cols = np.flatnonzero(ink.any(axis=0))
    assert len(cols) > 40, "no legible text on the sign"
    seen = ink[:, cols[0]:cols[-1] + 1].sum(axis=0).astype(float)
    name = w.facades.names[0]
    expected = np.concatenate([np.append(font.GLYPHS[i].sum(axis=0), 0) for i in font.encode(name)])
    expected = np.interp(np.linspace(0, len(expected) - 1, len(seen)), np.arange(len(expected)), expected)
    forward = np.corrcoef(seen, expected)[0, 1]
    mirrored = np.corrcoef(seen, expected[::-1])[0, 1]
    assert forward > 0.5 and forward > mirrored + 0.2, (name, forward, mirrored)
