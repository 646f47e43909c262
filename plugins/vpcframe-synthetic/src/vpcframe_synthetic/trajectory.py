"""From a route to a timed trajectory: smooth geometry, a lane offset, a speed profile with
stops, and poses at any time.

Geometry: the route's centre line is split at U-turns into runs; each run's corners are
rounded, the robot keeps to the right of the path with a slowly wandering offset, and runs are
joined by small semicircles (turning around). Speed: a cruise speed that varies along the
route, slower in turns, zero at stops (dwelling a few seconds), with limited acceleration. So
equal time and equal distance are different clocks, as on a real robot.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter1d

from vpcframe_synthetic.network import resample_polyline

_DS = 0.05  # metres between geometry samples


@dataclass(frozen=True)
class DriveStyle:
    """How one session drives.

    Attributes:
        cruise_mps: mean cruise speed (m/s).
        speed_variation: relative amplitude of the slow cruise-speed variation.
        lane_m: mean offset to the right of the path's centre line (m).
        lane_wander_m: amplitude of the lane offset's slow variation (m).
        stop_every_m: mean distance between stops (m).
        stop_s: ``(min, max)`` dwell time of a stop (s).
        accel_mps2: acceleration limit (m/s²). lateral_mps2: lateral acceleration limit in
            turns (m/s²).
        corner_radius_m: radius of rounded corners (m).
    """

    cruise_mps: float = 1.3
    speed_variation: float = 0.25
    lane_m: float = 0.8
    lane_wander_m: float = 0.35
    stop_every_m: float = 110.0
    stop_s: tuple[float, float] = (2.0, 10.0)
    accel_mps2: float = 0.35
    lateral_mps2: float = 0.5
    corner_radius_m: float = 3.0


@dataclass(frozen=True)
class Trajectory:
    """A timed path. ``s`` ``(N,)`` arc length (m), ``xy`` ``(N, 2)`` and ``yaw`` ``(N,)``
    (radians, unwrapped) of the geometry; ``time_knots``/``s_knots`` ``(M,)`` map time (s,
    non-decreasing) to arc length; ``duration`` in seconds; ``stops`` ``(k,)`` arc lengths
    of the stops."""

    s: np.ndarray
    xy: np.ndarray
    yaw: np.ndarray
    time_knots: np.ndarray
    s_knots: np.ndarray
    stops: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.time_knots[-1])

    @property
    def length(self) -> float:
        return float(self.s[-1])

    def at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Poses at times ``t`` (s): ``xy`` ``(n, 2)`` and unwrapped ``yaw`` ``(n,)``."""
        s = np.interp(t, self.time_knots, self.s_knots)
        x = np.interp(s, self.s, self.xy[:, 0])
        y = np.interp(s, self.s, self.xy[:, 1])
        return np.stack([x, y], axis=1), np.interp(s, self.s, self.yaw)


def smooth_noise(rng: np.random.Generator, wavelengths: tuple[float, float],
                 n: int = 4) -> Callable[[np.ndarray], np.ndarray]:
    """A fixed random smooth function of arc length, about in [-1, 1]: a sum of ``n``
    sinusoids with wavelengths drawn in ``wavelengths`` (metres) and random phases."""
    lam = rng.uniform(*wavelengths, n)
    phase = rng.uniform(0, 2 * math.pi, n)

    def f(s: np.ndarray) -> np.ndarray:
        waves = np.sin(2 * math.pi * np.asarray(s)[..., None] / lam + phase)
        return waves.sum(axis=-1) / math.sqrt(n) / 1.2

    return f


def _round_corners(line: np.ndarray, radius: float) -> np.ndarray:
    """Replace each corner of ``line`` by a quadratic Bézier of about ``radius``."""
    out = [line[0]]
    for i in range(1, len(line) - 1):
        a, p, b = line[i - 1], line[i], line[i + 1]
        d1, d2 = p - a, b - p
        l1, l2 = np.linalg.norm(d1), np.linalg.norm(d2)
        d1, d2 = d1 / l1, d2 / l2
        turn = math.acos(float(np.clip(d1 @ d2, -1.0, 1.0)))
        if turn < math.radians(3):
            out.append(p)
            continue
        lt = min(radius * math.tan(turn / 2), 0.45 * l1, 0.45 * l2)
        A, B = p - d1 * lt, p + d2 * lt
        t = np.linspace(0, 1, 14)[:, None]
        out.extend((1 - t) ** 2 * A + 2 * (1 - t) * t * p + t**2 * B)
    out.append(line[-1])
    pts = np.array(out)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9])
    return pts[keep]


def _offset_right(line: np.ndarray, offset: np.ndarray) -> np.ndarray:
    d = np.gradient(line, axis=0)
    d /= np.maximum(np.linalg.norm(d, axis=1), 1e-12)[:, None]
    right = np.stack([-d[:, 1], d[:, 0]], axis=1)
    return line + offset[:, None] * right


def _semicircle(a: np.ndarray, b: np.ndarray, ahead: np.ndarray, n: int = 24) -> np.ndarray:
    """Points from ``a`` to ``b`` on the half circle through the side ``ahead`` of them."""
    c = 0.5 * (a + b)
    r = 0.5 * np.linalg.norm(b - a)
    if r < 1e-6:
        return np.array([a, b])
    ex = (a - c) / r
    ey = ahead / np.linalg.norm(ahead)
    phi = np.linspace(0, math.pi, n)[:, None]
    return c + r * (np.cos(phi) * ex + np.sin(phi) * ey)


def build_geometry(centre: np.ndarray, uturns: list[int], style: DriveStyle,
                   rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """The driven path ``(N, 2)`` sampled every ``_DS`` metres and the arc lengths of its
    U-turns."""
    bounds = [0] + list(uturns) + [len(centre) - 1]
    runs = [centre[a:b + 1] for a, b in zip(bounds[:-1], bounds[1:])]
    wander = smooth_noise(rng, (15.0, 60.0))
    pieces: list[np.ndarray] = []
    s_run = 0.0
    for run in runs:
        smooth = resample_polyline(_round_corners(run, style.corner_radius_m), 0.1)
        seg = np.linalg.norm(np.diff(smooth, axis=0), axis=1)
        s_local = s_run + np.concatenate([[0.0], np.cumsum(seg)])
        pieces.append(_offset_right(smooth, style.lane_m + style.lane_wander_m * wander(s_local)))
        s_run = s_local[-1]
    path = [pieces[0]]
    for prev, nxt in zip(pieces[:-1], pieces[1:]):
        ahead = prev[-1] - prev[-2]
        path.append(_semicircle(prev[-1], nxt[0], ahead)[1:-1])
        path.append(nxt)
    pts = np.concatenate(path)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9])
    pts = resample_polyline(pts[keep], _DS)
    # Arc lengths of the U-turn tips: where the heading flips the most.
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    tips = []
    for piece in pieces[:-1]:
        end = piece[-1]
        tips.append(float(s[np.argmin(np.linalg.norm(pts - end, axis=1))]))
    return pts, np.array(tips)


def make_trajectory(centre: np.ndarray, uturns: list[int], style: DriveStyle,
                    rng: np.random.Generator, standstill_s: float = 3.0) -> Trajectory:
    """Time the route ``centre`` (with U-turns at ``uturns``) as ``style`` drives it.

    The robot stands still for ``standstill_s`` seconds at the start and at the end.
    """
    pts, tips = build_geometry(centre, uturns, style, rng)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    d = np.gradient(pts, axis=0)
    yaw = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    yaw = gaussian_filter1d(yaw, sigma=0.3 / _DS, mode="nearest")
    yaw = yaw + math.radians(1.0) * smooth_noise(rng, (2.0, 8.0))(s)  # small heading wobble
    curvature = np.abs(np.gradient(gaussian_filter1d(yaw, 0.5 / _DS, mode="nearest"), s))

    cruise = style.cruise_mps * (1.0 + style.speed_variation * smooth_noise(rng, (20, 120))(s))
    vmax = np.minimum(np.clip(cruise, 0.4, 2.2),
                      np.sqrt(style.lateral_mps2 / np.maximum(curvature, 1e-6)))
    # Stops: at most U-turn tips, and now and then anywhere.
    n_random = rng.poisson(max(s[-1], 1.0) / style.stop_every_m)
    stop_s = np.concatenate([tips[rng.random(len(tips)) < 0.6],
                             rng.uniform(0.05, 0.95, n_random) * s[-1]])
    stop_s = np.sort(stop_s)
    stop_idx = np.unique(np.clip(np.searchsorted(s, stop_s), 0, len(s) - 1))
    vmax[[0, -1]] = 0.0
    vmax[stop_idx] = 0.0
    v = vmax.copy()
    a2 = 2 * style.accel_mps2 * np.diff(s)
    for i in range(1, len(v)):  # forward pass: accelerate no faster than allowed
        v[i] = min(v[i], math.sqrt(v[i - 1] ** 2 + a2[i - 1]))
    for i in range(len(v) - 2, -1, -1):  # backward pass: brake in time
        v[i] = min(v[i], math.sqrt(v[i + 1] ** 2 + a2[i]))
    dt = 2 * np.diff(s) / np.maximum(v[:-1] + v[1:], 1e-3)
    t = np.concatenate([[0.0], np.cumsum(dt)]) + standstill_s
    # Insert the dwell of each stop: the robot reaches s[i] at t[i], leaves at t[i] + dwell,
    # and everything after it happens that much later.
    inner = stop_idx[(stop_idx > 0) & (stop_idx < len(s) - 1)]
    dwell = rng.uniform(*style.stop_s, len(inner))
    shift = np.zeros(len(s))
    for i, w in zip(inner, dwell):
        shift[i + 1:] += w
    t = t + shift
    kt = np.concatenate([[0.0], t, t[inner] + dwell, [t[-1] + standstill_s]])
    ks = np.concatenate([[0.0], s, s[inner], [s[-1]]])
    order = np.argsort(kt, kind="stable")
    kt, ks = kt[order], ks[order]
    return Trajectory(s=s, xy=pts, yaw=yaw, time_knots=kt, s_knots=ks, stops=s[stop_idx])
