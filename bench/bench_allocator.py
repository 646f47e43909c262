"""glibc malloc settings against the default: training-step time and page faults.

A training step of the K=100 EfficientNet-Lite0 classifier at 128² (batch 32, AdamW) frees and
re-allocates activations of several MiB each. glibc serves blocks above its mmap threshold
with fresh ``mmap`` calls and returns them on ``free``, so every step touches new pages: about
150 000 minor page faults a step on this machine (bench/end_to_end.md). Variants, each a fresh
process with the environment set before Python starts, in ``--rounds`` interleaved rounds:

* ``default``: glibc as configured;
* ``no-mmap``: ``MALLOC_MMAP_MAX_=0 MALLOC_TRIM_THRESHOLD_=4294967296`` (big blocks come from
  the heap, which is not trimmed, so pages stay mapped between steps);
* ``top-pad``: ``MALLOC_TOP_PAD_=268435456 MALLOC_TRIM_THRESHOLD_=4294967296``;
* ``mallopt``: what ``trainer.allocator=auto`` does in a job (``vpcframe/training/
  allocator.py``: ``mallopt`` after torch is imported, before the model is built).

Reports, per variant, the median seconds per step, minor faults per step and peak RSS over
the rounds, and the ratio of its step time to ``default`` in the same round (median of the ratios).

Usage::

    python bench/bench_allocator.py --rounds 5 --steps 20 --threads 2 --out bench/allocator.md
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

from machine import machine_line

REPO = Path(__file__).resolve().parents[1]

VARIANTS = {
    "default": {},
    "no-mmap": {"MALLOC_MMAP_MAX_": "0", "MALLOC_TRIM_THRESHOLD_": "4294967296"},
    "top-pad": {"MALLOC_TOP_PAD_": "268435456", "MALLOC_TRIM_THRESHOLD_": "4294967296"},
    # what a vpcframe job does (trainer.allocator=auto): mallopt at job start, torch imported
    "mallopt": {},
}
#: Variants that apply ``trainer.allocator``'s policy in the worker (``--allocator``).
POLICIES = {"mallopt": "auto"}

WORKER = str(Path(__file__).with_name("step_worker.py"))


def run_variant(name: str, threads: int, steps: int) -> dict[str, float]:
    env = {**os.environ, **VARIANTS[name], "PYTHONPATH": str(REPO)}
    policy = ["--allocator", POLICIES[name]] if name in POLICIES else []
    done = subprocess.run([sys.executable, WORKER, str(threads), str(steps), *policy], env=env,
                          capture_output=True, text=True, check=True)
    result = json.loads(done.stdout.strip().splitlines()[-1])
    if name in POLICIES:
        assert result["allocator"] == "keep-mapped", f"{name}: the policy was {result['allocator']}"
    return {"seconds": result["seconds_per_step"], "faults": result["faults_per_step"],
            "rss_gib": result["rss_gib"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()

    results: dict[str, list[dict[str, float]]] = {v: [] for v in args.variants}
    for r in range(args.rounds):
        order = args.variants if r % 2 == 0 else list(reversed(args.variants))
        for name in order:
            results[name].append(run_variant(name, args.threads, args.steps))
            last = results[name][-1]
            print(f"round {r + 1}: {name:8s} {last['seconds']:.3f} s/step, "
                  f"{last['faults']:.0f} faults/step", flush=True)
    lines = [f"{machine_line()}; {args.threads} torch threads, {args.steps} steps a process, "
             f"{args.rounds} interleaved rounds.", "",
             "| variant | environment | s/step (median) | minor faults/step | peak RSS GiB "
             "| step time vs default |",
             "|---|---|---|---|---|---|"]
    for name, rows in results.items():
        ratios = [row["seconds"] / base["seconds"]
                  for row, base in zip(rows, results.get("default", rows))]
        env = " ".join(f"{k}={v}" for k, v in VARIANTS[name].items()) or (
            f"(none; --allocator {POLICIES[name]})" if name in POLICIES else "(none)")
        lines.append(f"| {name} | `{env}` | {statistics.median(r['seconds'] for r in rows):.3f} | "
                     f"{statistics.median(r['faults'] for r in rows):.0f} | "
                     f"{statistics.median(r['rss_gib'] for r in rows):.2f} | "
                     f"{statistics.median(ratios):.3f} |")
    text = "\n".join(lines)
    print(text)
    if args.out:
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
