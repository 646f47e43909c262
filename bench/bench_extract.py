"""Throughput of descriptor extraction against a bare torch loop over the same model.

For each extractor, in ``--repeats`` rounds that run these back to back (rotating order):

* **bare**: ``model(x)`` under ``torch.inference_mode()`` over ready-made float batches
  ``(B, 3, S, S)`` in channels-last memory (what a hand-written ``x.permute(0, 3, 1, 2).float()``
  gives, and the faster layout for oneDNN's CPU convolutions; no loading, no preprocessing, no
  copy out) — the ceiling;
* **extract**: :func:`vpcframe.features.extract.extract_descriptors` on ``(N, S, S, 3)`` uint8
  images (model build, DataLoader batches, ``preprocess``, forward, copy into the output);
* **cache miss**: :func:`vpcframe.features.cache.compute_descriptors` into an empty cache
  (all of the above plus hashing and writing the entry).

The target is ``extract / bare >= 0.90`` (throughput ratio; reported as the median of the
per-round paired ratios, and as the ratio of the best rounds).

Usage::

    python bench/bench_extract.py --out bench/extract.md
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from vpcframe.features.batching import iterate_batches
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


_clock = time.perf_counter  # --clock cpu switches to time.process_time


def _bare(model: torch.nn.Module, batches: list[torch.Tensor]) -> float:
    t0 = _clock()
    with torch.inference_mode():
        for x in batches:
            model(x)
    return _clock() - t0


def _extract(extractor, session: Session, batch_size: int) -> float:
    t0 = _clock()
    extract_descriptors(extractor, session.images, batch_size, progress=False)
    return _clock() - t0


def _best(run, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = _clock()
        run()
        times.append(_clock() - t0)
    return min(times)


def _miss(extractor, session: Session, batch_size: int) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        t0 = _clock()
        compute_descriptors(extractor, session, Path(tmp), batch_size, progress=False)
        return _clock() - t0


def bench_one(name: str, n: int, batch_size: int, repeats: int) -> dict:
    """Throughputs (best of ``repeats``) and paired ratios (median over repeats) of one
    extractor. Each repeat runs bare, extract and cache-miss back to back, in a rotating order
    so that no side is always first after a pause."""
    extractor = get_registry().create("extractor", {"name": name, **CASES[name]})
    size = extractor.input_size
    session = _session(n, size)
    model = extractor.build_descriptor_model()
    gen = torch.Generator().manual_seed(0)
    batches = [torch.randn((min(batch_size, n - i), 3, size, size), generator=gen)
               .contiguous(memory_format=torch.channels_last) for i in range(0, n, batch_size)]
    runs = {
        "bare": lambda: _bare(model, batches),
        "extract": lambda: _extract(extractor, session, batch_size),
        "miss": lambda: _miss(extractor, session, batch_size),
    }
    for run in runs.values():  # warm-up (allocator, oneDNN primitives)
        run()
    times: dict[str, list[float]] = {k: [] for k in runs}
    order = list(runs)
    for i in range(repeats):
        for k in order[i % 3:] + order[:i % 3]:
            times[k].append(runs[k]())
    # The pipeline's own costs, timed alone (short, so little disturbed by other load).
    build = _best(lambda: extractor.build_descriptor_model(), 3)
    load = _best(lambda: list(iterate_batches(session.images, batch_size)), 3)
    uint8 = list(iterate_batches(session.images, batch_size))
    pre = _best(lambda: [extractor.preprocess(b) for b in uint8], 3)
    overhead = (build + load + pre) / min(times["bare"])
    ratio = statistics.median(b / e for b, e in zip(times["bare"], times["extract"]))
    ratio_miss = statistics.median(b / m for b, m in zip(times["bare"], times["miss"]))
    best = {k: n / min(v) for k, v in times.items()}
    return {"name": name, "size": size, "dim": extractor.descriptor_dim, **best,
            "ratio": ratio, "ratio_miss": ratio_miss,
            "ratio_best": min(times["bare"]) / min(times["extract"]),
            "build": build, "load": load, "pre": pre, "overhead": overhead}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n", type=int, default=256, help="images per measurement")
    parser.add_argument("--batch-size", type=int, default=64)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--threads", type=int, default=None, help="torch threads (default: torch's)")
    parser.add_argument("--clock", choices=("wall", "cpu"), default="wall",
                        help="wall: time.perf_counter; cpu: this process's CPU time (with "
                             "--threads 1, insensitive to other processes' load)")
    parser.add_argument("--extractors", nargs="+", default=list(CASES), choices=list(CASES))
    parser.add_argument("--out", type=Path, help="write the markdown report here")
    args = parser.parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)
    global _clock
    _clock = time.process_time if args.clock == "cpu" else time.perf_counter

    rows = []
    for name in args.extractors:
        row = bench_one(name, args.n, args.batch_size, args.repeats)
        print(f"{name}: bare {row['bare']:.0f} img/s, extract {row['extract']:.0f} img/s "
              f"(ratio {row['ratio']:.3f}, of best {row['ratio_best']:.3f}), "
              f"cache miss {row['miss']:.0f} img/s "
              f"(ratio {row['ratio_miss']:.3f})", flush=True)
        rows.append(row)

    lines = [
        "# Descriptor extraction throughput",
        "",
        "Command: `python bench/bench_extract.py "
        + " ".join(argv if argv is not None else sys.argv[1:]) + "`",
        "",
        f"Machine: {platform.processor() or platform.machine()}, {torch.get_num_threads()} torch "
        f"threads, {args.clock} clock, torch {torch.__version__}, CPU only; N = {args.n} images, batch "
        f"{args.batch_size}; {args.repeats} rounds, each running the three back to back in a "
        "rotating order. Throughputs are the best round; *ratio* is the median over rounds of "
        "the paired ratio bare time / pipeline time (robust to load from other processes).",
        "",
        "| extractor | input | D | bare loop (img/s) | extract_descriptors (img/s) | ratio | "
        "ratio of bests | compute_descriptors, cache miss (img/s) | ratio | "
        "model build / loading / preprocess (s) | overhead vs bare |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['name']} | {r['size']}² | {r['dim']} | {r['bare']:.0f} | {r['extract']:.0f} | "
            f"{r['ratio']:.3f} | {r['ratio_best']:.3f} | {r['miss']:.0f} | {r['ratio_miss']:.3f} | "
            f"{r['build']:.3f} / {r['load']:.3f} / {r['pre']:.3f} | {100 * r['overhead']:.1f}% |"
        )
    lines += [
        "",
        "*bare loop*: `model(x)` under `torch.inference_mode()` on ready float batches in "
        "channels-last memory. "
        "*extract_descriptors*: uint8 images → DataLoader batches → `preprocess` → model → "
        "numpy, model build included. *cache miss*: `compute_descriptors` into an empty cache "
        "(adds the lock, SHA-256 and the atomic write). *overhead*: model build + batch loading + "
        "preprocessing of all N images, each timed alone, as a share of the bare loop's time "
        "(the part of the pipeline that is not the forward pass). Target: ratio ≥ 0.90.",
        "",
    ]
    report = "\n".join(lines)
    print(report)
    if args.out:
        args.out.write_text(report)


if __name__ == "__main__":
    main()
