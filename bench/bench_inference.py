"""Inference throughput by engine and batch size, on the CPU this runs on.

For each network (a K=100 place classifier on an extractor's backbone, the way test inference
runs it: uint8 images → ``network_input`` → network) and each thread count, times ``--n``
images through

* **torch**: eager torch under ``torch.inference_mode`` (channels-last input), the best plain
  loop a user writes;
* **onnxruntime**: :func:`vpcframe.features.engine.inference_forward` with ONNX Runtime (the
  export is timed separately: it is paid once per job and call site),

at each batch size in ``--batches``, in ``--rounds`` interleaved rounds (the order rotates), and
reports the median images/s. The defaults ``data.eval_batch_size`` / ``data.feature_batch_size``
are chosen from this table, over all shapes.

Usage::

    python bench/bench_inference.py --out bench/inference.md
"""

from __future__ import annotations

import argparse
import itertools
import os
import statistics
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import torch
from machine import machine_line

from vpcframe.config.schema import ModelConfig
from vpcframe.features import engine as engines
from vpcframe.stages.finetune import build_classifier
from vpcframe.testing import create_plugin

REPO = Path(__file__).resolve().parents[1]
# name -> extractor config (random weights but efficientnet_lite0's: offline, same speed)
SHAPES: dict[str, dict] = {
    "efficientnet_lite0 128²": {"name": "efficientnet_lite0", "image_size": 128},
    "efficientnet_lite0 96²": {"name": "efficientnet_lite0", "image_size": 96},
    "efficientnet_lite0 224²": {"name": "efficientnet_lite0", "image_size": 224},
    "resnet18 128²": {"name": "resnet18", "weights": "none", "image_size": 128},
    "alexnet 224²": {"name": "alexnet", "weights": "none", "image_size": 224},
}


def bench_shape(label: str, cfg: dict, n: int, batches: list[int], threads: int,
                rounds: int) -> tuple[dict, float]:
    torch.set_num_threads(threads)
    ext = create_plugin("extractor", **cfg)
    model = build_classifier(ext, 100, ModelConfig(), augment=False).eval()
    size = ext.input_size
    images = torch.from_numpy(np.random.default_rng(0).integers(0, 256, (n, size, size, 3),
                                                                dtype=np.uint8))
    network = model.network().eval()
    with torch.inference_mode():
        example = model.network_input(images[:batches[0]])
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ort = engines.inference_forward(network, example, "onnxruntime", n, torch.device("cpu"))
    export_s = time.perf_counter() - t0
    runs = {"torch": engines.Forward(lambda x: network(x), "torch"), "onnxruntime": ort}

    def one(engine: str, bs: int) -> float:
        t = time.perf_counter()
        with torch.inference_mode():
            for i in range(0, n, bs):
                runs[engine].run(model.network_input(images[i:i + bs]))
        return n / (time.perf_counter() - t)

    cases = list(itertools.product(runs, batches))
    for engine, bs in cases:  # warm-up: allocator, oneDNN primitives, ORT's first runs
        one(engine, bs)
    rates: dict[tuple[str, int], list[float]] = {c: [] for c in cases}
    for r in range(rounds):
        k = r % len(cases)
        for case in cases[k:] + cases[:k]:
            rates[case].append(one(*case))
    med = {c: statistics.median(v) for c, v in rates.items()}
    print(label, threads, {f"{e}@{b}": round(v, 1) for (e, b), v in med.items()},
          f"export {export_s:.1f}s", flush=True)
    return med, export_s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=256, help="images per timed pass")
    ap.add_argument("--batches", default="8,16,32,64,128")
    ap.add_argument("--threads", default=None, help="comma list (default: 1 and all cores)")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--shapes", default=",".join(SHAPES))
    ap.add_argument("--out", type=Path, default=REPO / "bench" / "inference.md")
    args = ap.parse_args()
    batches = [int(b) for b in args.batches.split(",")]
    threads = ([int(t) for t in args.threads.split(",")] if args.threads
               else sorted({1, os.cpu_count() or 1}))
    load0, started = os.getloadavg()[0], time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    rows = []
    for label in args.shapes.split(","):
        for t in threads:
            med, export_s = bench_shape(label, SHAPES[label], args.n, batches, t, args.rounds)
            rows.append((label, t, med, export_s))
    write(args, rows, batches, started, load0, os.getloadavg()[0])


def write(args, rows, batches, started, load0, load1) -> None:
    head = " | ".join(f"torch {b}" for b in batches) + " | " + " | ".join(f"ORT {b}" for b in batches)
    lines = [
        "# Inference engines and batch sizes (`bench/bench_inference.py`)",
        "",
        f"{machine_line()}, torch {torch.__version__}, "
        f"{started}, load average before/after {load0:.1f} / {load1:.1f}. Command: "
        f"`python bench/bench_inference.py {' '.join(sys.argv[1:])}`.",
        "",
        "Images/s (median of the rounds) of a K=100 classifier from uint8 images, preprocessing "
        "included; **bold**: the best of each row's engine. *ORT×*: best ONNX Runtime / best "
        "torch. *export*: seconds to export and check the ONNX model (once per job).",
        "",
        f"| network | threads | {head} | ORT× | export s |",
        "|---|---|" + "---|" * (2 * len(batches)) + "---|---|",
    ]
    for label, t, med, export_s in rows:
        cells = []
        for engine in ("torch", "onnxruntime"):
            best = max(med[(engine, b)] for b in batches)
            cells += [(f"**{med[(engine, b)]:.0f}**" if med[(engine, b)] == best
                       else f"{med[(engine, b)]:.0f}") for b in batches]
        gain = max(med[("onnxruntime", b)] for b in batches) / max(med[("torch", b)] for b in batches)
        lines.append(f"| {label} | {t} | {' | '.join(cells)} | {gain:.2f} | {export_s:.1f} |")
    # Which one batch size loses least against each row's best, over all rows and engines.
    loss = {}
    for b in batches:
        worst = min(med[(e, b)] / max(med[(e, c)] for c in batches)
                    for _, _, med, _ in rows for e in ("torch", "onnxruntime"))
        loss[b] = worst
    lines += ["", "Worst fraction of a row's best throughput that one fixed batch size gets "
              "(over every row and engine above):", "",
              "| batch | " + " | ".join(str(b) for b in batches) + " |",
              "|---|" + "---|" * len(batches),
              "| worst / best | " + " | ".join(f"{loss[b]:.2f}" for b in batches) + " |", ""]
    args.out.write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
