"""Benchmark of the synthetic campus renderer (one process = one core).

Measures, on the ``default`` world (``--preset`` for another), images per second of

* ``render``: :meth:`Renderer.render` alone (ray casting, shading, camera model), at
  128×128 (the target: >= 100 images/s per core) and at other sizes;
* ``render+store``: rendering plus writing the JPEG TIFF in the NCLT layout (what generation
  does per image).

Poses are random points on the paths with random headings (seeded). Each number is the best
of ``--repeats`` runs of ``--n`` images.

Usage::

    python bench/bench_render.py [--n 200] [--repeats 3] [--sizes 128x128 160x120 256x256]
                                 [--preset default]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

import numpy as np
from vpcframe_synthetic.camera import Camera
from vpcframe_synthetic.presets import PRESETS
from vpcframe_synthetic.render import Renderer
from vpcframe_synthetic.weather import WEATHERS
from vpcframe_synthetic.world import generate_world

from vpcframe.data import nclt_layout


def _poses(world, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    pts, _ = world.network.sample_points(1.0)
    rng = np.random.default_rng(seed)
    return pts[rng.integers(0, len(pts), n)], rng.uniform(0, 2 * np.pi, n)


def _rate(fn, n: int, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return n / best


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=200, help="images per run")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--sizes", nargs="+", default=["128x128", "160x120", "256x256"])
    ap.add_argument("--preset", default="default", help="world size (tiny, default, nclt_scale)")
    args = ap.parse_args(argv)
    world = generate_world(PRESETS[args.preset], 0)
    xy, yaw = _poses(world, args.n)
    print(f"{args.preset} world: {len(world.buildings)} buildings, {len(world.walls().p)} walls, "
          f"{len(world.trees)} trees, {len(world.poles)} poles; {args.n} random poses, "
          f"best of {args.repeats}; cores available: {os.cpu_count()}, 1 used\n")
    print("| size | weather | render img/s | render+store img/s |")
    print("|---|---|---|---|")
    for size in args.sizes:
        w, h = (int(v) for v in size.split("x"))
        for name in ("cloudy_bare", "sunny_foliage"):
            r = Renderer(world, WEATHERS[name], Camera(width=w, height=h))

            def render() -> None:
                for k in range(args.n):
                    r.render(xy[k, 0], xy[k, 1], yaw[k], seed=k)

            with tempfile.TemporaryDirectory() as tmp:
                def render_store() -> None:
                    for k in range(args.n):
                        img = r.render(xy[k, 0], xy[k, 1], yaw[k], seed=k)
                        nclt_layout.write_camera_image(tmp, "2012-03-31", 5, k, img)

                rates = (_rate(render, args.n, args.repeats),
                         _rate(render_store, args.n, args.repeats))
            print(f"| {w}×{h} | {name} | {rates[0]:.0f} | {rates[1]:.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
