"""Facades of the synthetic buildings: per-building parameters and the procedural shader.

A facade is addressed by ``(building, u, v)``: ``u`` metres along the building's perimeter
(continuous around corners, 0 at its first vertex) and ``v`` metres above the ground. Each
building draws its own palette, material, window grid, floor bands, pilasters and decals (signs
with letters, doors), so that buildings are distinct and recognisable from any side.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vpcframe_synthetic import font
from vpcframe_synthetic.texture import pulse, window_step

#: Wall colours (RGB in [0, 1]): bricks, stones, concretes, paints, panels.
WALL_PALETTE = np.array([
    (0.62, 0.24, 0.18), (0.44, 0.21, 0.17), (0.80, 0.66, 0.44), (0.90, 0.86, 0.74),
    (0.62, 0.63, 0.62), (0.30, 0.32, 0.36), (0.93, 0.93, 0.91), (0.86, 0.56, 0.26),
    (0.38, 0.50, 0.70), (0.22, 0.50, 0.48), (0.50, 0.34, 0.24), (0.88, 0.72, 0.24),
    (0.76, 0.36, 0.30), (0.52, 0.66, 0.40), (0.66, 0.46, 0.64), (0.22, 0.28, 0.50),
    (0.80, 0.50, 0.56), (0.40, 0.58, 0.30), (0.30, 0.62, 0.78), (0.58, 0.20, 0.36),
])
#: Trim / accent colours.
ACCENT_PALETTE = np.array([
    (0.95, 0.95, 0.93), (0.15, 0.15, 0.16), (0.70, 0.15, 0.12), (0.18, 0.30, 0.60),
    (0.20, 0.45, 0.28), (0.85, 0.72, 0.30), (0.55, 0.55, 0.55), (0.40, 0.25, 0.15),
])
#: Sign panels (vivid) and their text colour.
SIGN_PALETTE = np.array([
    (0.80, 0.10, 0.10), (0.10, 0.25, 0.70), (0.10, 0.50, 0.20), (0.95, 0.80, 0.10),
    (0.95, 0.50, 0.10), (0.45, 0.15, 0.55), (0.96, 0.96, 0.96), (0.08, 0.08, 0.10),
    (0.00, 0.55, 0.60), (0.85, 0.30, 0.55),
])
SIGN_TEXT = np.array([
    (1.0, 1.0, 1.0), (1.0, 1.0, 1.0), (1.0, 1.0, 1.0), (0.1, 0.1, 0.1), (0.1, 0.1, 0.1),
    (1.0, 0.9, 0.3), (0.7, 0.1, 0.1), (0.95, 0.8, 0.2), (1.0, 1.0, 1.0), (1.0, 1.0, 1.0),
])
#: Material codes.
PLAIN, BRICK, PANELS = 0, 1, 2
#: Decal slots per building: a sign above the entrance, its door, a sign high on another wall.
N_DECALS = 3
MAX_CHARS = 10
_SYLLABLES = ("AR", "BEL", "CO", "DEN", "EL", "FOR", "GRA", "HAL", "IN", "KER", "LAB", "MA",
              "NOR", "OX", "PER", "RO", "SA", "TEC", "UL", "VAN", "WES", "ZO")


@dataclass(frozen=True)
class Facades:
    """Structure-of-arrays facade parameters of B buildings (lengths in metres).

    ``base``/``accent``/``glass`` ``(B, 3)`` colours; ``material`` ``(B,)`` code; ``floor_h``,
    ``height``; window grid ``win_period``, ``win_offset``, ``win_w``, ``win_h``, ``win_sill``;
    ``first_floor`` (0: windows from the ground floor up, 1: the ground floor is a storefront);
    ``feature_colour`` ``(B, 3)``, ``feature_period``, ``feature_w``: full-height bands of a
    second colour (stair cores, corner towers) every ``feature_period`` m (``feature_w`` 0 =
    none);
    ``band`` (floor band height, 0 = none), ``pilaster_every`` (windows between pilasters, 0 =
    none), ``pilaster_w``, ``cornice_h``, ``reflectivity`` of the glass.

    Decals ``(B, N_DECALS)``: ``decal_u0/u1/v0/v1`` rectangle (``u1 <= u0`` = unused),
    ``decal_colour`` ``(B, N_DECALS, 3)``, ``decal_ink`` ``(B, N_DECALS, 3)`` text colour,
    ``decal_glyphs`` ``(B, N_DECALS, MAX_CHARS)`` indices into :data:`font.GLYPHS`,
    ``decal_nchars`` ``(B, N_DECALS)`` (0 = no text). ``names`` the text of each main sign.
    """

    base: np.ndarray
    accent: np.ndarray
    glass: np.ndarray
    material: np.ndarray
    floor_h: np.ndarray
    height: np.ndarray
    win_period: np.ndarray
    win_offset: np.ndarray
    win_w: np.ndarray
    win_h: np.ndarray
    win_sill: np.ndarray
    first_floor: np.ndarray
    feature_colour: np.ndarray
    feature_period: np.ndarray
    feature_w: np.ndarray
    band: np.ndarray
    pilaster_every: np.ndarray
    pilaster_w: np.ndarray
    cornice_h: np.ndarray
    reflectivity: np.ndarray
    decal_u0: np.ndarray
    decal_u1: np.ndarray
    decal_v0: np.ndarray
    decal_v1: np.ndarray
    decal_colour: np.ndarray
    decal_ink: np.ndarray
    decal_glyphs: np.ndarray
    decal_nchars: np.ndarray
    names: tuple[str, ...]


def _name(rng: np.random.Generator) -> str:
    word = "".join(rng.choice(_SYLLABLES, size=int(rng.integers(2, 4))))
    if rng.random() < 0.4:
        word = word[:6] + " " + str(int(rng.integers(1, 10)))
    return word[:MAX_CHARS]


def sample_facades(
    heights: np.ndarray,
    floor_h: np.ndarray,
    wall_lengths: list[np.ndarray],
    entrance_wall: np.ndarray,
    rng: np.random.Generator,
) -> Facades:
    """Draw the facades of B buildings.

    Args:
        heights: ``(B,)`` building heights (m). floor_h: ``(B,)`` storey heights (m).
        wall_lengths: per building, the ``(P_b,)`` lengths of its walls in perimeter order.
        entrance_wall: ``(B,)`` index of the wall that faces a path (gets the entrance sign).
        rng: the world's random generator.
    """
    n = len(heights)
    wall_order = rng.permutation(len(WALL_PALETTE))
    base = WALL_PALETTE[wall_order[np.arange(n) % len(WALL_PALETTE)]]
    base = np.clip(base * rng.uniform(0.92, 1.08, (n, 1)) + rng.normal(0, 0.02, (n, 3)), 0, 1)
    accent = ACCENT_PALETTE[rng.integers(0, len(ACCENT_PALETTE), n)]
    glass = np.clip(np.array([0.10, 0.13, 0.17]) + rng.normal(0, 0.03, (n, 3)), 0.02, 0.4)
    material = rng.choice([PLAIN, BRICK, PANELS], size=n, p=[0.4, 0.35, 0.25])
    ribbon = rng.random(n) < 0.25
    win_period = rng.uniform(1.8, 3.6, n)
    win_w = np.where(ribbon, win_period - 0.25, win_period * rng.uniform(0.35, 0.65, n))
    win_h = floor_h * np.where(ribbon, rng.uniform(0.45, 0.6, n), rng.uniform(0.35, 0.55, n))
    win_sill = rng.uniform(0.7, 1.0, n) * (floor_h - win_h) * 0.8
    first_floor = (rng.random(n) < 0.35).astype(np.int64)
    feature_colour = WALL_PALETTE[(wall_order[np.arange(n) % len(WALL_PALETTE)]
                                   + rng.integers(3, len(WALL_PALETTE) - 3, n)) % len(WALL_PALETTE)]
    feature_period = rng.uniform(12.0, 30.0, n)
    feature_w = np.where(rng.random(n) < 0.6, rng.uniform(2.5, 6.0, n), 0.0)
    band = np.where(rng.random(n) < 0.45, rng.uniform(0.15, 0.45, n), 0.0)
    pilaster_every = np.where(rng.random(n) < 0.35, rng.integers(2, 5, n), 0)
    pilaster_w = rng.uniform(0.4, 0.9, n)
    cornice_h = rng.uniform(0.3, 1.0, n)
    reflectivity = rng.uniform(0.25, 0.6, n)

    u0 = np.zeros((n, N_DECALS))
    u1 = np.zeros((n, N_DECALS))
    v0 = np.zeros((n, N_DECALS))
    v1 = np.zeros((n, N_DECALS))
    colour = np.zeros((n, N_DECALS, 3))
    ink = np.zeros((n, N_DECALS, 3))
    glyphs = np.zeros((n, N_DECALS, MAX_CHARS), dtype=np.int64)
    nchars = np.zeros((n, N_DECALS), dtype=np.int64)
    names = []
    for b in range(n):
        lengths = wall_lengths[b]
        starts = np.concatenate([[0.0], np.cumsum(lengths)[:-1]])
        k = int(entrance_wall[b])
        L = lengths[k]
        name = _name(rng)
        names.append(name)
        # Entrance sign over the door, on the wall facing the path.
        centre = starts[k] + L * rng.uniform(0.35, 0.65)
        width = min(0.8 * L, 0.75 * len(name) + rng.uniform(0.6, 1.6))
        top = floor_h[b] - 0.15
        sh = rng.uniform(0.7, 1.1)
        sign = int(rng.integers(0, len(SIGN_PALETTE)))
        u0[b, 0], u1[b, 0] = centre - width / 2, centre + width / 2
        v0[b, 0], v1[b, 0] = top - sh, top
        colour[b, 0], ink[b, 0] = SIGN_PALETTE[sign], SIGN_TEXT[sign]
        g = font.encode(name)
        glyphs[b, 0, : len(g)], nchars[b, 0] = g, len(g)
        # The door.
        dw = rng.uniform(1.6, 2.6)
        u0[b, 1], u1[b, 1] = centre - dw / 2, centre + dw / 2
        v0[b, 1], v1[b, 1] = 0.0, min(2.5, top - sh - 0.1)
        colour[b, 1] = np.clip(accent[b] * 0.5 + 0.05, 0, 1)
        # A big sign high on the longest other wall (most buildings).
        others = [j for j in np.argsort(-lengths) if j != k and lengths[j] > 6.0]
        if others and rng.random() < 0.7 and heights[b] > 7.0:
            j = int(others[0])
            text = name.split(" ")[0][: int(rng.integers(3, 7))]
            width = min(0.7 * lengths[j], 1.3 * len(text) + 1.0)
            c = starts[j] + lengths[j] * rng.uniform(0.3, 0.7)
            hi = heights[b] - cornice_h[b] - 0.3
            tall = rng.uniform(1.2, 2.0)
            sign = int(rng.integers(0, len(SIGN_PALETTE)))
            u0[b, 2], u1[b, 2], v0[b, 2], v1[b, 2] = c - width / 2, c + width / 2, hi - tall, hi
            colour[b, 2], ink[b, 2] = SIGN_PALETTE[sign], SIGN_TEXT[sign]
            g = font.encode(text)
            glyphs[b, 2, : len(g)], nchars[b, 2] = g, len(g)
    f32 = np.float32
    return Facades(
        base=base.astype(f32), accent=accent.astype(f32), glass=glass.astype(f32),
        material=material.astype(np.int64), floor_h=floor_h.astype(f32),
        height=heights.astype(f32), win_period=win_period.astype(f32),
        win_offset=rng.uniform(0, 1, n).astype(f32) * win_period.astype(f32),
        win_w=win_w.astype(f32), win_h=win_h.astype(f32), win_sill=win_sill.astype(f32),
        first_floor=first_floor, feature_colour=feature_colour.astype(f32),
        feature_period=feature_period.astype(f32),
        feature_w=np.minimum(feature_w, feature_period * 0.5).astype(f32),
        band=band.astype(f32), pilaster_every=pilaster_every,
        pilaster_w=pilaster_w.astype(f32), cornice_h=cornice_h.astype(f32),
        reflectivity=reflectivity.astype(f32), decal_u0=u0.astype(f32), decal_u1=u1.astype(f32),
        decal_v0=v0.astype(f32), decal_v1=v1.astype(f32), decal_colour=colour.astype(f32),
        decal_ink=ink.astype(f32), decal_glyphs=glyphs, decal_nchars=nchars, names=tuple(names),
    )


def _mix(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    return a + (b - a) * t[:, None]


def shade_facades(
    f: Facades, bid: np.ndarray, u: np.ndarray, v: np.ndarray, fu: np.ndarray, fv: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Unlit facade colour at n points.

    Args:
        f: the facades. bid: ``(n,)`` building index. u, v: ``(n,)`` facade coordinates (m).
        fu, fv: ``(n,)`` pixel footprint on the wall in metres along ``u`` and ``v`` (the
            filter widths that keep fine patterns from aliasing).

    Returns:
        ``(albedo, glass)``: ``(n, 3)`` float32 colour in [0, 1] of the opaque wall, and
        ``(n,)`` float32 share of glass (windows) at each point, in [0, 1].
    """
    def at(a: np.ndarray) -> np.ndarray:
        return np.take(a, bid, axis=0)

    fh, accent, m = at(f.floor_h), at(f.accent), at(f.material)
    col = at(f.base)
    fw_ = at(f.feature_w)
    fp = at(f.feature_period)
    col = _mix(col, at(f.feature_colour), pulse(u, fp, fw_ / fp, fu) * (fw_ > 0))
    brick = pulse(v, 0.3, 0.2, fv) * (m == BRICK)
    seams = np.maximum(pulse(u, 1.5, 0.05, fu), pulse(v, fh * 0.5, 0.06, fv)) * (m == PANELS)
    col = col * (1.0 - 0.22 * brick - 0.3 * seams)[:, None]
    band_h = at(f.band)
    col = _mix(col, accent, pulse(v, fh, band_h / fh, fv) * (band_h > 0))

    period = at(f.win_period)
    du = u - at(f.win_offset)
    every = at(f.pilaster_every)
    pil_w = at(f.pilaster_w)
    pil_period = period * np.maximum(every, 1)
    pil = pulse(du + 0.5 * pil_w, pil_period, pil_w / pil_period, fu) * (every > 0)
    col = _mix(col, accent * 0.9, pil)

    height = at(f.height)
    top = height - at(f.cornice_h)
    storefront = at(f.first_floor)
    wu = pulse(du, period, at(f.win_w) / period, fu)
    wv = pulse(v - at(f.win_sill), fh, at(f.win_h) / fh, fv)
    glass = wu * wv * window_step(v, storefront * fh, top - 0.3, fv) * (1.0 - pil)
    shop = window_step(v, 0.3, fh - 0.5, fv) * pulse(du, 1.6, 0.88, fu) * (storefront > 0)
    glass = np.maximum(glass, shop)
    cornice = window_step(v, top, height + 1.0, fv)
    col = _mix(col, accent, cornice)
    glass = glass * (1.0 - cornice)

    u0, u1 = at(f.decal_u0), at(f.decal_u1)  # (n, N_DECALS)
    v0, v1 = at(f.decal_v0), at(f.decal_v1)
    inside = (u[:, None] >= u0) & (u[:, None] < u1) & (v[:, None] >= v0) & (v[:, None] < v1)
    idx = np.nonzero(inside.any(axis=1))[0]
    if len(idx):
        k = np.argmax(inside[idx], axis=1)  # the first decal slot that holds the point
        b = bid[idx]
        du0, du1 = u0[idx, k], u1[idx, k]
        dv0, dv1 = v0[idx, k], v1[idx, k]
        paint = f.decal_colour[b, k]
        n_chars = f.decal_nchars[b, k]
        has_text = n_chars > 0
        w = du1 - du0
        ru = (du1 - u[idx]) / w  # u runs right to left as seen from outside: text reads left to right
        rv = (dv1 - v[idx]) / (dv1 - dv0)
        tu = (ru - 0.06) / 0.88 * np.maximum(n_chars, 1)
        tv = (rv - 0.16) / 0.68
        char = np.clip(np.floor(tu).astype(np.int64), 0, MAX_CHARS - 1)
        rows, cols = font.GLYPH_ROWS, font.GLYPH_COLS
        gx = np.floor((tu - np.floor(tu)) * (cols + 1)).astype(np.int64)  # + 1: letter spacing
        gy = np.floor(tv * rows).astype(np.int64)
        ok = has_text & (tu >= 0) & (char < n_chars) & (gx < cols) & (gy >= 0) & (gy < rows)
        glyph = f.decal_glyphs[b, k, char]
        ink = ok & font.GLYPHS[glyph, np.clip(gy, 0, rows - 1), np.clip(gx, 0, cols - 1)]
        # Letters narrower than ~4 pixels blur into a tint of the panel.
        char_w = w * 0.88 / np.maximum(n_chars, 1)
        sharp = np.clip((char_w / fu[idx] - 3.0) / 3.0, 0.0, 1.0)
        amount = sharp * ink + (1.0 - sharp) * 0.3 * has_text
        col[idx] = _mix(paint, f.decal_ink[b, k], amount.astype(np.float32))
        glass[idx] = 0.0
    return col.astype(np.float32), glass.astype(np.float32)
