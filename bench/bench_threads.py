"""Two one-thread jobs against one two-thread job: training throughput of the whole machine.

Each worker process builds the K=100 EfficientNet-Lite0 classifier at 128² (random weights, as
fast as the ImageNet ones) and times ``--steps`` AdamW training steps on batches of 32 uint8
images (after two warm-up steps). Layouts, in ``--rounds`` interleaved rounds:

* ``1 × N threads``: one process with torch's ``N`` = all cores;
* ``N × 1 thread``: ``N`` processes at once, one torch thread each (a sweep's
  ``hydra/launcher=joblib hydra.launcher.n_jobs=N trainer.num_threads=1``).

Reports images per second of the machine (all processes together), median over the rounds:
which layout a sweep of independent jobs should use on this CPU.

Usage::

    python bench/bench_threads.py --rounds 5 --out bench/threads.md
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

from machine import machine_line

REPO = Path(__file__).resolve().parents[1]

WORKER = str(Path(__file__).with_name("step_worker.py"))


def run_layout(processes: int, threads: int, steps: int) -> float:
    """Images per second of ``processes`` workers with ``threads`` torch threads each."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
    procs = [subprocess.Popen([sys.executable, WORKER, str(threads), str(steps), "--wait"], env=env,
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
             for _ in range(processes)]
    for p in procs:
        assert p.stdout.readline().strip() == "READY"
    t0 = time.perf_counter()
    for p in procs:
        p.stdin.write("go\n")
        p.stdin.flush()
    results = [json.loads(p.stdout.readline()) for p in procs]
    wall = time.perf_counter() - t0
    for p in procs:
        p.wait()
    return sum(r["images"] for r in results) / wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=12)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--out", type=Path, default=REPO / "bench" / "threads.md")
    args = ap.parse_args()
    cores = os.cpu_count() or 1
    layouts = {f"1 × {cores} threads": (1, cores), f"{cores} × 1 thread": (cores, 1)}
    started, load0 = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), os.getloadavg()[0]
    rates: dict[str, list[float]] = {k: [] for k in layouts}
    names = list(layouts)
    for r in range(args.rounds):
        for name in names[r % 2:] + names[:r % 2]:
            rates[name].append(run_layout(*layouts[name], args.steps))
            print(name, f"{rates[name][-1]:.1f} img/s", flush=True)
    base = statistics.median(rates[names[0]])
    lines = ["# One multi-thread job or several one-thread jobs (`bench/bench_threads.py`)", "",
             f"{machine_line()}; {started}; load average before/after {load0:.1f} / "
             f"{os.getloadavg()[0]:.1f}. EfficientNet-Lite0 128², K=100, batch 32, AdamW; "
             f"{args.steps} timed steps per worker, {args.rounds} interleaved rounds.", "",
             "| layout | machine img/s (median) | min–max | vs one process |", "|---|---|---|---|"]
    for name in names:
        med = statistics.median(rates[name])
        lines.append(f"| {name} | {med:.1f} | {min(rates[name]):.1f}–{max(rates[name]):.1f} "
                     f"| {med / base:.2f} |")
    lines += ["", f"Command: `python bench/bench_threads.py {' '.join(sys.argv[1:])}`", ""]
    args.out.write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
