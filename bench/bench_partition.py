"""Benchmark of the partitioning strategies: wall time and peak memory on synthetic sessions.

Each case runs in its own Python process (so peak-RSS numbers do not inherit another case's
heap). A case builds a synthetic drive of N images (5 Hz, ~1.2 m/s with stops, revisits) and,
for the appearance strategies, an (N, D) float32 feature matrix with place-dependent structure;
then it times ``strategy.partition`` and samples the process RSS every 5 ms in a thread. The
reported memory is the peak RSS increase during ``partition`` divided by the feature matrix size
(the target for the paper's appearance strategies at N = 25k, D = 4096 is <= 2.0, in <= 60 s).
The 1-minute load average during each case is reported too: scikit-learn's OpenMP k-means
slows down by an order of magnitude when other processes compete for the cores.

    ~/.cache/vpcframe-venv/bin/python bench/bench_partition.py            # all cases
    ~/.cache/vpcframe-venv/bin/python bench/bench_partition.py --quick    # N = 2000 only
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import threading
import time

import numpy as np

#: (strategy name, params, N, D) of every case; D = 0 means no features.
CASES = [
    ("time", {"K": 728}, 25_000, 0),
    ("location", {"K": 728}, 25_000, 0),
    ("grid_heading", {}, 25_000, 0),
    ("adaptive_cells", {"img_max": 50, "heading_bins": 4}, 25_000, 0),
    ("time_appearance", {"K": 50}, 2_000, 4096),
    ("location_appearance", {"K": 50}, 2_000, 4096),
    ("appearance_graph", {"K": 50}, 2_000, 4096),
    ("appearance_graph", {"K": 200, "pca_dim": 64}, 3_000, 4096),
    ("time_appearance", {"K": 728}, 25_000, 4096),
    ("location_appearance", {"K": 728}, 25_000, 4096),
    ("location_appearance", {"K": 728, "kmeans": "full"}, 25_000, 4096),
    ("location_appearance", {"K": 728, "pca_dim": 128}, 25_000, 4096),
    ("appearance_graph", {"K": 728}, 25_000, 4096),
]

PAGE = os.sysconf("SC_PAGE_SIZE")


def rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * PAGE


class PeakRSS:
    """Samples the RSS in a background thread; ``peak`` is the largest value seen."""

    def __init__(self, interval_s: float = 0.005) -> None:
        self.interval_s = interval_s
        self.peak = rss_bytes()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.is_set():
            self.peak = max(self.peak, rss_bytes())
            time.sleep(self.interval_s)

    def __enter__(self) -> "PeakRSS":
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()
        self.peak = max(self.peak, rss_bytes())


def synthetic_drive(n: int, seed: int = 0):
    """A drive of n images at 5 Hz: a random walk on a street grid with stops and revisits."""
    from vpcframe.types import Poses

    rng = np.random.default_rng(seed)
    heading = np.zeros(n)
    turns = rng.random(n) < 0.004
    heading = np.cumsum(np.where(turns, rng.choice([-np.pi / 2, np.pi / 2], n), 0.0))
    heading += rng.normal(0, 0.02, n)
    moving = np.repeat(rng.random(n // 50 + 1) > 0.1, 50)[:n]  # ~10% of 10 s blocks stand still
    speed = np.where(moving, 1.2, 0.0)
    steps = np.column_stack([np.cos(heading), np.sin(heading)]) * (speed * 0.2)[:, None]
    xy = np.cumsum(steps, axis=0)
    utime = (np.arange(n, dtype=np.int64) * 200_000) + 1_333_000_000_000_000
    return Poses(utime, xy, heading)


def synthetic_features(poses, dim: int, seed: int = 0) -> np.ndarray:
    """(N, dim) float32: a 32-d smooth function of the pose mapped to dim, plus noise."""
    rng = np.random.default_rng(seed + 1)
    n = len(poses)
    freq = rng.normal(0, 1 / 40.0, (2, 32))
    phase = rng.uniform(0, 2 * np.pi, 32)
    mixing = rng.normal(size=(32, dim)).astype(np.float32) / np.sqrt(32)
    out = np.empty((n, dim), dtype=np.float32)
    for start in range(0, n, 2048):
        xy = poses.xy[start : start + 2048]
        code = np.cos(xy @ freq + phase).astype(np.float32)
        block = code @ mixing
        block += 0.3 * rng.standard_normal(block.shape, dtype=np.float32)
        np.maximum(block, 0.0, out=block)  # ReLU, like fc6
        out[start : start + 2048] = block
    return out


def run_case(name: str, params: dict, n: int, dim: int) -> dict:
    # Libraries are imported before measuring: their code and one-off set-up are not the
    # strategy's memory or time.
    import scipy.spatial  # noqa: F401
    import sklearn.cluster  # noqa: F401
    import sklearn.decomposition  # noqa: F401
    import sklearn.neighbors  # noqa: F401

    from vpcframe.plugins.registry import get_registry

    poses = synthetic_drive(n)
    features = synthetic_features(poses, dim) if dim else None
    strategy = get_registry().create("strategy", {"name": name, **params})
    strategy.check_inputs(n)
    load_before = os.getloadavg()[0]
    before = rss_bytes()
    with PeakRSS() as peak:
        t0 = time.perf_counter()
        labels = strategy.partition(poses, features, seed=0)
        seconds = time.perf_counter() - t0
    increase = peak.peak - before
    feature_bytes = 0 if features is None else features.nbytes
    return {
        "strategy": name,
        "params": params,
        "n": n,
        "dim": dim,
        "seconds": seconds,
        "images_per_s": n / seconds,
        "n_classes": int(labels.max()) + 1,
        "peak_increase_mb": increase / 2**20,
        "peak_over_features": (increase / feature_bytes) if feature_bytes else None,
        "load": max(load_before, os.getloadavg()[0]),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="only the cases with N <= 3000")
    parser.add_argument("--case", type=int, help=argparse.SUPPRESS)  # internal: run one case
    args = parser.parse_args()
    if args.case is not None:
        print(json.dumps(run_case(*CASES[args.case])))
        return
    rows = []
    for i, (name, params, n, _dim) in enumerate(CASES):
        if args.quick and n > 3000:
            continue
        out = subprocess.run([sys.executable, __file__, "--case", str(i)], check=True,
                             capture_output=True, text=True)
        row = json.loads(out.stdout.strip().splitlines()[-1])
        rows.append(row)
        print(f"done: {name} {params} N={n}: {row['seconds']:.2f} s", file=sys.stderr)
    print("| strategy | params | N | D | time [s] | images/s | classes | peak RSS increase [MB] "
          "| peak / features | load avg |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        ratio = "–" if r["peak_over_features"] is None else f"{r['peak_over_features']:.2f}"
        params = ", ".join(f"{k}={v}" for k, v in r["params"].items()) or "defaults"
        print(f"| {r['strategy']} | {params} | {r['n']} | {r['dim'] or '–'} | {r['seconds']:.2f} "
              f"| {r['images_per_s']:.0f} | {r['n_classes']} | {r['peak_increase_mb']:.0f} | {ratio} "
              f"| {r['load']:.1f} |")


if __name__ == "__main__":
    main()
