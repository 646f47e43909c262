"""Benchmark of :func:`vpcframe.groundtruth.match_to_training` against brute force.

Two synthetic drives (smooth random walks in a box, ~1 m between images, so both revisit
places in every direction) stand in for a training and a test session. The script checks the
fast matcher gives exactly the brute-force answer on a subset, times both there (ratio), and
times the fast matcher at full scale (25k x 25k by default, NCLT's size).

    ~/.cache/vpcframe-venv/bin/python bench/bench_groundtruth.py [--n 25000] [--n-check 5000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from vpcframe.geometry import heading_difference_deg
from vpcframe.groundtruth import match_to_training
from vpcframe.types import Poses


def random_drive(n: int, rng: np.random.Generator, box_m: float = 400.0, step_m: float = 1.0) -> Poses:
    """``n`` poses of a smooth random walk that bounces inside a ``box_m`` square."""
    xy = np.empty((n, 2))
    yaw = np.empty(n)
    pos, heading = rng.uniform(0, box_m, 2), rng.uniform(-np.pi, np.pi)
    turn = rng.normal(0, 0.05, n)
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
    """The rule, all pairs, vectorised over chunks of test images."""
    out = np.full(len(test), -1, dtype=np.int64)
    for s in range(0, len(test), chunk):
        t = slice(s, s + chunk)
        d = test.xy[t, None, :] - train.xy[None, :, :]
        dist = np.sqrt(d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1])
        ok = heading_difference_deg(train.yaw[None, :], test.yaw[t, None]) <= max_heading_deg
        dist = np.where(ok, dist, np.inf)
        best = np.argmin(dist, axis=1)
        best_d = dist[np.arange(len(best)), best]
        out[t] = np.where(best_d <= max_distance_m, best, -1)
    return out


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
    train, test = random_drive(args.n, rng), random_drive(args.n, rng)
    h, d = 20.0, 18.0

    sub = np.sort(rng.choice(args.n, size=min(args.n_check, args.n), replace=False))
    tr_s, te_s = train.subset(sub), test.subset(sub)
    t_fast_s, fast_s = timed(match_to_training, tr_s, te_s, h, d)
    t_brute_s, brute_s = timed(brute_force, tr_s, te_s, h, d)
    n_diff = int(np.count_nonzero(fast_s != brute_s))
    print(f"check {len(sub)} x {len(sub)}: fast {t_fast_s:.3f} s, brute force {t_brute_s:.3f} s, "
          f"speed-up x{t_brute_s / t_fast_s:.1f}, disagreements {n_diff}, "
          f"valid {np.count_nonzero(fast_s >= 0)}")
    if n_diff:
        raise SystemExit("fast matcher disagrees with brute force")

    t_fast, fast = timed(match_to_training, train, test, h, d)
    print(f"full {args.n} x {args.n}: fast {t_fast:.3f} s ({args.n / t_fast:,.0f} test images/s), "
          f"valid {np.count_nonzero(fast >= 0)}")
    # Brute force grows as N*M: extrapolate its full-scale time from the check.
    t_brute_est = t_brute_s * (args.n / len(sub)) ** 2
    print(f"brute force at full scale, extrapolated (N*M): {t_brute_est:.1f} s, "
          f"ratio x{t_brute_est / t_fast:.0f}")


if __name__ == "__main__":
    main()
