"""A vectorized 2.5-D ray caster for the synthetic campus.

For one pose, every pixel column casts a horizontal ray. Rays are intersected at once (numpy,
columns × primitives) with the front-facing building walls (segments) and with the round
objects (circles: trunks, poles, crowns); the nearest few hits of each kind per column become
*layers* with a depth and a vertical extent, which perspective maps to a range of rows
(``row slope = (z - camera height) / depth``). Each pixel shows the nearest layer that covers
it (bare crowns have holes), else the ground (floor casting into the ground colour map) below
the horizon or the sky above it. Walls are textured procedurally by the hit's position along
the wall and its height (:mod:`vpcframe_synthetic.facades`); then distance fog, the
weather's colour grading, vignetting and seeded sensor noise.

Poses follow :mod:`vpcframe.types`: ``x`` north, ``y`` east (metres), ``yaw`` radians with the
camera looking along ``(cos yaw, sin yaw)``; the image's right side is ``(-sin yaw, cos yaw)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from vpcframe_synthetic.appearance import Appearance, make_appearance
from vpcframe_synthetic.camera import Camera
from vpcframe_synthetic.facades import shade_facades
from vpcframe_synthetic.ground import GROUND_RES_M
from vpcframe_synthetic.scene import CONE, CROWN, CYLINDER, ELLIPSOID, Scene, compile_scene
from vpcframe_synthetic.weather import Weather
from vpcframe_synthetic.world import World

#: Nearest wall hits and round-object hits kept per column.
WALL_LAYERS, ROUND_LAYERS = 3, 3
_NEAR_M = 0.2
_LUMA = np.array([0.299, 0.587, 0.114], dtype=np.float32)


def _nearest(depth: np.ndarray, k: int) -> np.ndarray:
    """Column-wise indices ``(W, k)`` of the k smallest entries of ``depth`` ``(W, n)``, n >= k."""
    if depth.shape[1] == k:
        return np.broadcast_to(np.arange(k), depth.shape).copy()
    return np.argpartition(depth, k - 1, axis=1)[:, :k]


def _take(a: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """``a[idx]`` along the first axis (``np.take`` is much faster than fancy indexing)."""
    return np.take(a, idx, axis=0)


class Renderer:
    """Renders upright RGB images of ``world`` under ``weather`` through ``camera``.

    Construction prepares the weather's assets (a fraction of a second); :meth:`render` is
    then a pure function of the pose and the frame seed.
    """

    def __init__(self, world: World, weather: Weather, camera: Camera,
                 max_range_m: float = 260.0) -> None:
        self.world, self.weather, self.camera = world, weather, camera
        self.scene: Scene = compile_scene(world)
        self.look: Appearance = make_appearance(world, self.scene, weather)
        self.max_range_m = float(max_range_m)
        f32 = np.float32
        self.f = camera.focal_px
        self.xs = camera.column_slopes()
        self.ys = camera.row_slopes()
        self.dnorm = np.sqrt(1.0 + self.xs**2)
        H, W = camera.height, camera.width
        yy, xx = np.meshgrid(np.linspace(-1, 1, H), np.linspace(-1, 1, W), indexing="ij")
        self.vignette = (1.0 - 0.22 * (xx**2 + yy**2) / 2.0).astype(f32)[..., None]
        self._ys3 = self.ys.astype(f32)[:, None, None]
        self._wall_e = self.scene.walls.q - self.scene.walls.p
        self._half_fov = float(self.xs[-1]) * 1.05
        self._fog_colour = np.asarray(weather.fog_colour, f32)
        # Sky rows: fixed elevation index per pixel; the azimuth moves with the yaw.
        n_sky = int(np.count_nonzero(self.ys >= 0))
        self._n_sky = n_sky
        el = np.arctan(self.ys[:n_sky, None] / self.dnorm[None, :])
        sky = self.look.sky
        self._sky_el = np.minimum((el / (math.pi / 2) * sky.shape[0]).astype(np.int64),
                                  sky.shape[0] - 1)
        self._col_az = np.arctan(self.xs)
        # Ground rows: depth, mip level, fog factor are fixed per row/pixel for a level camera.
        gy = self.ys[n_sky:]
        depth = camera.height_m / -gy
        self._ground_depth = depth
        foot = np.sqrt(depth**2 / (camera.height_m * self.f) * depth / self.f)
        level = np.clip(np.floor(np.log2(np.maximum(foot / GROUND_RES_M, 1.0))), 0,
                        len(self.look.ground_levels) - 1).astype(np.int64)
        self._ground_bands = [(int(lev), np.nonzero(level == lev)[0]) for lev in np.unique(level)]
        dist = depth[:, None] * self.dnorm[None, :]
        fog = np.exp(-dist / weather.fog_distance_m).astype(f32)[..., None]
        self._ground_fog = fog
        self._ground_fog_add = (1.0 - fog) * self._fog_colour
        # Crown textures: leafy crowns and conifers use the coarse one; bare deciduous crowns
        # a fine one stretched along the height (twigs), both sampled at metric scales.
        ro, fol = self.scene.rounds, weather.foliage
        deciduous = ro.material == CROWN
        self._crown_textures = np.stack([self.look.crown_noise, self.look.twig_noise])
        self._tex_id = (deciduous & (fol < 0.5)).astype(np.int64)
        self._tex_su = np.where(deciduous, 0.05 + 0.40 * fol, 0.45) / ro.radius
        self._tex_sv = np.where(deciduous, 0.15 + 0.30 * fol, 0.45).astype(np.float32)

    # ------------------------------------------------------------------------------------
    def render(self, x: float, y: float, yaw: float, seed: int | Sequence[int]) -> np.ndarray:
        """The ``(H, W, 3)`` uint8 upright image at pose ``(x, y, yaw)``.

        ``seed`` drives the frame's sensor noise and exposure wobble: same pose and seed give
        the same bytes.
        """
        return self.expose(self.render_linear(x, y, yaw), seed)

    def expose(self, linear: np.ndarray, seed: int | Sequence[int]) -> np.ndarray:
        """Apply the weather's camera (grading, exposure, vignette, noise) to a linear image."""
        w = self.weather
        rng = np.random.default_rng(seed)
        gain = np.float32(1.0 + w.exposure_jitter * rng.standard_normal())
        luma = (linear @ _LUMA)[..., None]
        img = luma + (linear - luma) * np.float32(w.saturation)
        img *= np.asarray(w.tint, dtype=np.float32) * gain
        np.clip(img, 0.0, 1.0, out=img)
        if w.gamma != 1.0:
            np.power(img, np.float32(w.gamma), out=img)
        img *= self.vignette
        noise = rng.standard_normal(img.shape, dtype=np.float32)
        img += noise * np.float32(w.noise_sigma / 255.0)
        img *= 255.0
        img += 0.5
        np.clip(img, 0, 255, out=img)
        return img.astype(np.uint8)

    # ------------------------------------------------------------------------------------
    def _wall_layers(self, o: np.ndarray, fwd: np.ndarray, d: np.ndarray):
        """Nearest ``WALL_LAYERS`` front-facing wall hits per column: depth ``(W, K)`` (inf =
        none), segment id ``(W, K)``, position along the segment in [0, 1] ``(W, K)``."""
        w = self.scene.walls
        rel = w.p - o
        e = self._wall_e
        front = np.einsum("ij,ij->i", rel, w.normal) < 0.0
        t = np.clip(-np.einsum("ij,ij->i", rel, e) / (w.length**2), 0.0, 1.0)
        near = rel + t[:, None] * e
        dist = np.hypot(near[:, 0], near[:, 1])
        ahead = (rel @ fwd > 0.0) | ((rel + e) @ fwd > 0.0)
        sel = np.nonzero(front & ahead & (dist < self.max_range_m))[0]
        W, K = len(d), WALL_LAYERS
        if len(sel) == 0:
            return np.full((W, K), np.inf), np.zeros((W, K), np.int64), np.zeros((W, K))
        r, es = _take(rel, sel), _take(e, sel)
        den = d[:, :1] * es[:, 1] - d[:, 1:] * es[:, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            tt = (r[:, 0] * es[:, 1] - r[:, 1] * es[:, 0]) / den
            ss = (r[:, 0] * d[:, 1:] - r[:, 1] * d[:, :1]) / den
        dep = np.where((tt > _NEAR_M) & (ss >= 0.0) & (ss <= 1.0), tt, np.inf)
        if dep.shape[1] < K:
            pad = K - dep.shape[1]
            dep = np.pad(dep, ((0, 0), (0, pad)), constant_values=np.inf)
            ss = np.pad(ss, ((0, 0), (0, pad)))
            sel = np.pad(sel, (0, pad))
        idx = _nearest(dep, K)
        return np.take_along_axis(dep, idx, 1), sel[idx], np.take_along_axis(ss, idx, 1)

    def _round_layers(self, o: np.ndarray, fwd: np.ndarray, right: np.ndarray, dn: np.ndarray):
        """Nearest ``ROUND_LAYERS`` round-object hits per column: depth, object id, lateral
        offset of the ray in the object's radius ``[-1, 1]``, bottom and top height of the
        silhouette at that column, and the hit point ``(W, K, 2)``."""
        ro = self.scene.rounds
        W, K = len(dn), ROUND_LAYERS
        rel = ro.centre - o
        along = rel @ fwd
        lateral = np.abs(rel @ right)
        sel = np.nonzero((along > -ro.radius) & (along < self.max_range_m * 0.7)
                         & (lateral < along * self._half_fov + ro.radius + 1.0))[0]
        if len(sel) == 0:
            z = np.zeros((W, K))
            return np.full((W, K), np.inf), np.zeros((W, K), np.int64), z, z, z, \
                np.zeros((W, K, 2))
        r = _take(rel, sel)
        a = dn @ r.T
        b = dn[:, :1] * r[:, 1] - dn[:, 1:] * r[:, 0]
        radius = ro.radius[sel]
        reff = np.where(ro.min_px[sel], np.maximum(radius, 0.6 * a / self.f), radius)
        te = a - np.sqrt(np.maximum(reff**2 - b**2, 0.0))
        dep = np.where((np.abs(b) < reff) & (te > _NEAR_M), te / self.dnorm[:, None], np.inf)
        if dep.shape[1] < K:
            pad = K - dep.shape[1]
            dep = np.pad(dep, ((0, 0), (0, pad)), constant_values=np.inf)
            b = np.pad(b, ((0, 0), (0, pad)))
            reff = np.pad(reff, ((0, 0), (0, pad)), constant_values=1.0)
            te = np.pad(te, ((0, 0), (0, pad)))
            sel = np.pad(sel, (0, pad))
        idx = _nearest(dep, K)
        depth = np.take_along_axis(dep, idx, 1)
        obj = sel[idx]
        lat = np.clip(np.take_along_axis(b, idx, 1) / np.take_along_axis(reff, idx, 1), -1, 1)
        z0, z1, shape = ro.z0[obj], ro.z1[obj], ro.shape[obj]
        q = np.sqrt(1.0 - lat**2)
        zc, rz = 0.5 * (z0 + z1), 0.5 * (z1 - z0)
        lo = np.where(shape == ELLIPSOID, zc - rz * q, z0)
        hi = np.where(shape == ELLIPSOID, zc + rz * q,
                      np.where(shape == CONE, z1 - np.abs(lat) * (z1 - z0), z1))
        hit = o + np.take_along_axis(te, idx, 1)[..., None] * dn[:, None, :]
        return depth, obj, lat, lo, hi, hit

    # ------------------------------------------------------------------------------------
    def _background(self, o: np.ndarray, yaw: float, d: np.ndarray) -> np.ndarray:
        """Sky above the horizon and the (fogged) ground below it, ``(H, W, 3)`` float32."""
        look = self.look
        H, W = self.camera.height, self.camera.width
        out = np.empty((H, W, 3), dtype=np.float32)
        n_sky = self._n_sky
        sky = look.sky
        az = (yaw + self._col_az) % (2 * math.pi)
        ai = np.minimum((az / (2 * math.pi) * sky.shape[1]).astype(np.int64), sky.shape[1] - 1)
        out[:n_sky] = sky[self._sky_el, ai[None, :]]
        grid = self.world.grid
        ground = out[n_sky:]
        for lev, rows in self._ground_bands:
            tex = look.ground_levels[lev]
            res = GROUND_RES_M * 2**lev
            pts = o + self._ground_depth[rows, None, None] * d[None, :, :]
            r = np.floor((pts[..., 0] - grid.origin[0]) / res).astype(np.int64)
            c = np.floor((pts[..., 1] - grid.origin[1]) / res).astype(np.int64)
            ok = (r >= 0) & (r < tex.shape[0]) & (c >= 0) & (c < tex.shape[1])
            flat = np.where(ok, r * tex.shape[1] + c, 0)
            vals = _take(tex.reshape(-1, 3), flat.ravel()).reshape(len(rows), W, 3)
            vals = vals.astype(np.float32) * np.float32(1 / 255.0)
            if not ok.all():
                vals[~ok] = look.ground_far
            ground[rows] = vals
        ground *= self._ground_fog
        ground += self._ground_fog_add
        return out

    def render_linear(self, x: float, y: float, yaw: float) -> np.ndarray:
        """The ``(H, W, 3)`` float32 image in [0, 1] before the camera model."""
        cam, look, wthr = self.camera, self.look, self.weather
        hc, f = cam.height_m, self.f
        o = np.array([x, y], dtype=np.float64)
        fwd = np.array([math.cos(yaw), math.sin(yaw)])
        right = np.array([-math.sin(yaw), math.cos(yaw)])
        d = fwd[None, :] + self.xs[:, None] * right[None, :]
        dn = d / self.dnorm[:, None]

        wd, wseg, wpos = self._wall_layers(o, fwd, d)
        rd, robj, rlat, rlo, rhi, rhit = self._round_layers(o, fwd, right, dn)
        walls, rounds = self.scene.walls, self.scene.rounds
        depth = np.concatenate([wd, rd], axis=1).astype(np.float32)  # (W, L)
        lo_z = np.concatenate([np.zeros_like(wd), rlo], axis=1).astype(np.float32)
        wall_top = walls.z1[wseg] if len(walls.z1) else np.zeros_like(wd)
        hi_z = np.concatenate([wall_top, rhi], axis=1).astype(np.float32)
        lo_y = (lo_z - np.float32(hc)) / depth
        hi_y = (hi_z - np.float32(hc)) / depth
        ys3 = self._ys3
        covered = (ys3 >= lo_y[None]) & (ys3 <= hi_y[None])  # (H, W, L)

        # Holes in crowns: a texture decides which pixels of the silhouette are opaque.
        if len(rounds):
            density = look.round_density[robj]
        else:
            density = np.ones(robj.shape, dtype=np.float32)
        porous = (density < 1.0) & np.isfinite(rd)
        if porous.any():
            cols = np.nonzero(porous.any(axis=1))[0]
            rdc = np.where(porous[cols], rd[cols], 0.0).astype(np.float32)
            z = np.float32(hc) + ys3 * rdc[None]  # (H, Wc, K)
            ti, vi, ui = self._crown_coords(robj[cols], rhit[cols], z)
            holes = self._crown_textures[ti, vi, ui] > density[cols][None]
            covered[:, cols, WALL_LAYERS:] &= ~holes
        zbuf = np.where(covered, depth[None], np.float32(np.inf))
        choice = np.argmin(zbuf, axis=2)
        obj = covered.any(axis=2)
        out = self._background(o, yaw, d)

        # Walls.
        I, J = np.nonzero(obj & (choice < WALL_LAYERS))
        if len(I):
            L = choice[I, J]
            seg = wseg[J, L]
            dep = wd[J, L]
            u = _take(walls.u0, seg) + wpos[J, L] * _take(walls.length, seg)
            v = hc + self.ys[I] * dep
            bid = _take(walls.building, seg)
            fv = dep / f
            nrm = _take(walls.normal, seg)
            dnj = _take(dn, J)
            cos = np.abs(dnj[:, 0] * nrm[:, 0] + dnj[:, 1] * nrm[:, 1])
            fu = fv * _take(self.dnorm, J) / np.maximum(cos, 0.12)
            fac = self.world.facades
            albedo, glass = shade_facades(fac, bid, u.astype(np.float32), v.astype(np.float32),
                                          fu.astype(np.float32), fv.astype(np.float32))
            light = _take(look.wall_light, seg)[:, None]
            ao = (0.8 + 0.2 * np.clip(v / 1.2, 0.0, 1.0)).astype(np.float32)[:, None]
            wall_c = albedo * (light * ao)
            refl = np.asarray(wthr.window_reflection, np.float32) * \
                _take(fac.reflectivity, bid)[:, None]
            glass_c = _take(fac.glass, bid) * light + refl
            col = wall_c + (glass_c - wall_c) * glass[:, None]
            out[I, J] = self._fog(col, dep * _take(self.dnorm, J))

        # Round objects.
        I, J = np.nonzero(obj & (choice >= WALL_LAYERS))
        if len(I):
            L = choice[I, J] - WALL_LAYERS
            k = robj[J, L]
            dep = rd[J, L]
            z = hc + self.ys[I] * dep
            hit = rhit[J, L]
            nh = hit - _take(rounds.centre, k)
            nh /= np.maximum(np.hypot(nh[:, 0], nh[:, 1]), 1e-9)[:, None]
            z0, z1 = _take(rounds.z0, k), _take(rounds.z1, k)
            zc, rz = 0.5 * (z0 + z1), np.maximum(0.5 * (z1 - z0), 1e-3)
            shape = _take(rounds.shape, k)
            nz = np.where(shape == ELLIPSOID, np.clip((z - zc) / rz, -1, 1),
                          np.where(shape == CONE, 0.45, 0.0))
            horiz = np.sqrt(1.0 - nz**2)
            sun = look.sun
            lit = (nh[:, 0] * sun[0] + nh[:, 1] * sun[1]) * horiz + nz * sun[2]
            light = wthr.ambient + wthr.sun_strength * np.clip(lit, 0.0, None)
            col = _take(look.round_colour, k) * light[:, None].astype(np.float32)
            crown = (_take(rounds.material, k) >= CROWN) & (shape != CYLINDER)
            if crown.any():
                ti, vi, ui = self._crown_coords(k[crown], hit[crown], z[crown])
                col[crown] *= (0.65 + 0.7 * self._crown_textures[ti, vi, ui])[:, None]
            out[I, J] = self._fog(col, dep * _take(self.dnorm, J))
        return out

    def _crown_coords(self, obj: np.ndarray, hit: np.ndarray, z: np.ndarray):
        """Indices ``(texture, row, col)`` into the crown textures for hits on crowns,
        view-consistent: the angle of the hit point around the trunk and its height.
        ``obj``/``hit`` are ``(...)``/``(..., 2)``; ``z`` is ``obj.shape`` or
        ``(H,) + obj.shape``."""
        ro = self.scene.rounds
        flat = obj.ravel()
        c = _take(ro.centre, flat).reshape(obj.shape + (2,))
        ang = np.arctan2(hit[..., 1] - c[..., 1], hit[..., 0] - c[..., 0])
        phase = _take(ro.phase, flat).reshape(obj.shape)
        per_radian = 1.0 / _take(self._tex_su, flat).reshape(obj.shape)
        ui = np.floor(ang * per_radian + phase).astype(np.int64) % 64
        inv_sv = (1.0 / _take(self._tex_sv, flat)).reshape(obj.shape)
        ti = _take(self._tex_id, flat).reshape(obj.shape)
        if z.ndim == obj.ndim + 1:
            vi = np.floor(z * inv_sv[None] + phase[None]).astype(np.int64) % 64
            return np.broadcast_to(ti[None], z.shape), vi, np.broadcast_to(ui[None], z.shape)
        vi = np.floor(z * inv_sv + phase).astype(np.int64) % 64
        return ti, vi, ui

    def _fog(self, col: np.ndarray, dist: np.ndarray) -> np.ndarray:
        k = np.exp(-dist / self.weather.fog_distance_m).astype(np.float32)[:, None]
        return col * k + self._fog_colour * (1.0 - k)
