"""Benchmark of :func:`vpcframe.groundtruth.match_to_training` against brute force.

Synthetic drives (smooth random walks in a box, so they revisit places in every direction)
stand in for a training and a test session, in three scenarios (see :func:`scenarios`). For
each, the script checks that the fast matcher gives exactly the brute-force answer on an
evenly spaced subset, times both there (speed-up), and times the fast matcher at full scale
(25k x 25k by default, NCLT's size) against brute force extrapolated as N*M.

    ~/.cache/vpcframe-venv/bin/python bench/bench_groundtruth.py [--n 25000] [--n-check 5000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from vpcframe.geometry import heading_difference_deg
from vpcframe.groundtruth import (
    DISTANCE_TOLERANCE_M,
    HEADING_TOLERANCE_DEG,
    match_to_training,
)
from vpcframe.types import Poses


def random_drive(
    n: int, rng: np.random.Generator, box_m: float = 400.0, step_m: float = 1.0,
    turn_std: float = 0.05,
) -> Poses:
    """``n`` poses of a smooth random walk (heading change per step ~ N(0, ``turn_std``) rad)
    that bounces inside a ``box_m`` square."""
    xy = np.empty((n, 2))
    yaw = np.empty(n)
    pos, heading = rng.uniform(0, box_m, 2), rng.uniform(-np.pi, np.pi)
    turn = rng.normal(0, turn_std, n)
    for i in range(n):
        heading += turn[i]
        nxt = pos + step_m * np.array([np.cos(heading), np.sin(heading)])
        if not (0 <= nxt[0] <= box_m and 0 <= nxt[1] <= box_m):
            heading += np.pi * rng.uniform(0.5, 1.5)
            nxt = np.clip(pos, 0, box_m)
        pos = nxt
        xy[i], yaw[i] = pos, heading
    return Poses(np.arange(n, dtype=np.int64) * 200_000, xy, np.angle(np.exp(1j * yaw)))


def brute_force(train: Poses, test: Poses, max_heading_deg: float, max_distance_m: float,
                chunk: int = 512) -> np.ndarray:
    """The rule, all pairs, vectorised over chunks of test images (same tolerances)."""
    out = np.full(len(test), -1, dtype=np.int64)
    for s in range(0, len(test), chunk):
        t = slice(s, s + chunk)
        d = test.xy[t, None, :] - train.xy[None, :, :]
        dist = np.sqrt(d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1])
        hd = heading_difference_deg(train.yaw[None, :], test.yaw[t, None])
        ok = hd <= max_heading_deg + HEADING_TOLERANCE_DEG
        dist = np.where(ok, dist, np.inf)
        best = np.argmin(dist, axis=1)
        best_d = dist[np.arange(len(best)), best]
        out[t] = np.where(best_d <= max_distance_m + DISTANCE_TOLERANCE_M, best, -1)
    return out


def scenarios(n: int, rng: np.random.Generator) -> dict[str, tuple[Poses, Poses]]:
    """Named (train, test) pairs of ``n`` poses each.

    * ``drives``: two independent drives (~1 m steps): the ordinary case.
    * ``offset22``: a dense, nearly straight drive (0.2 m steps) and its copy with 0.5 m noise
      and every heading turned 22°: the nearest images are almost always just outside the
      heading window, so the matcher must look past them (its worst case).
    * ``stops``: the robot stands still 50 images at a time (exact duplicate positions, ties).
    """
    drives = (random_drive(n, rng), random_drive(n, rng))
    dense = random_drive(n, rng, step_m=0.2, turn_std=0.005)
    offset = Poses(dense.utime, dense.xy + rng.normal(0, 0.5, dense.xy.shape),
                   np.angle(np.exp(1j * (dense.yaw + np.radians(22.0)))))
    n_stops = max(1, n // 50)
    xy = np.repeat(rng.uniform(0, 150, (n_stops, 2)), 50, axis=0)[:n]
    yaw = np.repeat(rng.uniform(-np.pi, np.pi, n_stops), 50)[:n]
    t = np.arange(len(xy), dtype=np.int64)
    stops = (Poses(t, xy, yaw), Poses(t, xy[::-1].copy(), yaw[::-1].copy()))
    return {"drives": drives, "offset22": (dense, offset), "stops": stops}


def timed(fn, *args) -> tuple[float, np.ndarray]:
    t0 = time.perf_counter()
    result = fn(*args)
    return time.perf_counter() - t0, result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=25_000, help="train and test size, full scale")
    parser.add_argument("--n-check", type=int, default=5_000, help="size of the brute-force check")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    h, d = 20.0, 18.0
    print("| scenario | check N=M | fast (s) | brute force (s) | speed-up | disagreements "
          "| full N=M | fast (s) | valid | brute force, extrapolated (s) | ratio |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    failed = False
    for name, (train, test) in scenarios(args.n, rng).items():
        n = len(train)
        step = max(1, n // args.n_check)
        sub = np.arange(0, n, step)
        tr_s, te_s = train.subset(sub), test.subset(sub)
        t_fast_s, fast_s = timed(match_to_training, tr_s, te_s, h, d)
        t_brute_s, brute_s = timed(brute_force, tr_s, te_s, h, d)
        n_diff = int(np.count_nonzero(fast_s != brute_s))
        failed |= n_diff > 0
        t_fast, fast = timed(match_to_training, train, test, h, d)
        t_brute_est = t_brute_s * (n / len(sub)) ** 2  # all pairs: grows as N*M
        print(f"| {name} | {len(sub)} | {t_fast_s:.3f} | {t_brute_s:.2f} | "
              f"x{t_brute_s / t_fast_s:.0f} | {n_diff} | {n} | {t_fast:.3f} | "
              f"{np.count_nonzero(fast >= 0)} | {t_brute_est:.0f} | x{t_brute_est / t_fast:.0f} |")
    if failed:
        raise SystemExit("the fast matcher disagrees with brute force")


if __name__ == "__main__":
    main()
