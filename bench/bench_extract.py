"""Throughput of descriptor extraction against a bare torch loop over the same model.

For each extractor, measured back to back (alternating, ``--repeats`` times each, best of):

* **bare**: ``model(x)`` under ``torch.inference_mode()`` over ready-made float batches
  ``(B, 3, S, S)`` (no loading, no preprocessing, no copy out) — the ceiling;
* **extract**: :func:`vpcframe.features.extract.extract_descriptors` on ``(N, S, S, 3)`` uint8
  images (model build, DataLoader batches, ``preprocess``, forward, copy into the output);
* **cache miss**: :func:`vpcframe.features.cache.compute_descriptors` into an empty cache
  (all of the above plus hashing and writing the entry).

The target is ``extract / bare >= 0.90`` (throughput ratio).

Usage::

    python bench/bench_extract.py --out bench/extract.md
"""

from __future__ import annotations

import argparse
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from vpcframe.features.cache import compute_descriptors
from vpcframe.features.extract import extract_descriptors
from vpcframe.plugins.registry import get_registry
from vpcframe.types import Poses, Session

# name -> config overrides (offline: real weights only for efficientnet_lite0)
CASES: dict[str, dict] = {
    "efficientnet_lite0": {"image_size": 128},
    "alexnet": {"weights": "none", "image_size": 224},
    "resnet18": {"weights": "none", "image_size": 128},
    "colorhist": {"image_size": 64},
}


def _session(n: int, size: int) -> Session:
    images = np.random.default_rng(0).integers(0, 256, (n, size, size, 3), dtype=np.uint8)
    poses = Poses(np.arange(n, dtype=np.int64), np.zeros((n, 2)), np.zeros(n))
    return Session("bench", poses, images, f"bench-{n}-{size}-{time.time_ns()}")


def _bare(model: torch.nn.Module, batches: list[torch.Tensor]) -> float:
    t0 = time.perf_counter()
    with torch.inference_mode():
        for x in batches:
            model(x)
    return time.perf_counter() - t0


def bench_one(name: str, n: int, batch_size: int, repeats: int) -> dict:
    extractor = get_registry().create("extractor", {"name": name, **CASES[name]})
    size = extractor.input_size
    session = _session(n, size)
    model = extractor.build_descriptor_model()
    gen = torch.Generator().manual_seed(0)
    batches = [torch.randn((min(batch_size, n - i), 3, size, size), generator=gen)
               for i in range(0, n, batch_size)]
    _bare(model, batches[:1])  # warm-up
    extract_descriptors(extractor, session.images[:batch_size], batch_size, progress=False)
    bare, extract, miss = [], [], []
    for _ in range(repeats):
        bare.append(_bare(model, batches))
        t0 = time.perf_counter()
        extract_descriptors(extractor, session.images, batch_size, progress=False)
        extract.append(time.perf_counter() - t0)
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            compute_descriptors(extractor, session, Path(tmp), batch_size, progress=False)
            miss.append(time.perf_counter() - t0)
    t_bare, t_extract, t_miss = (min(t) for t in (bare, extract, miss))
    return {
        "name": name, "size": size, "dim": extractor.descriptor_dim,
        "bare": n / t_bare, "extract": n / t_extract, "miss": n / t_miss,
        "ratio": t_bare / t_extract, "ratio_miss": t_bare / t_miss,
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n", type=int, default=512, help="images per measurement")
    parser.add_argument("--batch-size", type=int, default=64)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--extractors", nargs="+", default=list(CASES), choices=list(CASES))
    parser.add_argument("--out", type=Path, help="write the markdown report here")
    args = parser.parse_args(argv)

    rows = []
    for name in args.extractors:
        row = bench_one(name, args.n, args.batch_size, args.repeats)
        print(f"{name}: bare {row['bare']:.0f} img/s, extract {row['extract']:.0f} img/s "
              f"(ratio {row['ratio']:.3f}), cache miss {row['miss']:.0f} img/s "
              f"(ratio {row['ratio_miss']:.3f})", flush=True)
        rows.append(row)

    lines = [
        "# Descriptor extraction throughput",
        "",
        "Command: `python bench/bench_extract.py "
        + " ".join(argv if argv is not None else sys.argv[1:]) + "`",
        "",
        f"Machine: {platform.processor() or platform.machine()}, {torch.get_num_threads()} torch "
        f"threads, torch {torch.__version__}, CPU only; N = {args.n} images, batch "
        f"{args.batch_size}; best of {args.repeats} alternating back-to-back runs of each "
        "(best-of filters out load from other processes on the machine).",
        "",
        "| extractor | input | D | bare loop (img/s) | extract_descriptors (img/s) | ratio | "
        "compute_descriptors, cache miss (img/s) | ratio |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['name']} | {r['size']}² | {r['dim']} | {r['bare']:.0f} | {r['extract']:.0f} | "
            f"{r['ratio']:.3f} | {r['miss']:.0f} | {r['ratio_miss']:.3f} |"
        )
    lines += [
        "",
        "*bare loop*: `model(x)` under `torch.inference_mode()` on ready float batches. "
        "*extract_descriptors*: uint8 images → DataLoader batches → `preprocess` → model → "
        "numpy, model build included. *cache miss*: `compute_descriptors` into an empty cache "
        "(adds the lock, SHA-256 and the atomic write). Target: ratio ≥ 0.90.",
        "",
    ]
    report = "\n".join(lines)
    print(report)
    if args.out:
        args.out.write_text(report)


if __name__ == "__main__":
    main()
