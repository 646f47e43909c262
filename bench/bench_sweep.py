"""A 12-job sweep (4 strategies × 3 seeds, the same data) against the plain script run 12 times.

The script side is what a user without a framework does: ``bench/peer_script.py`` once per
(strategy, seed), back to back, each process decoding the images and computing what it needs.
The vpcframe side is one multirun over the same 12 configurations with matched settings (those
of ``bench/bench_end_to_end.py``), from an empty cache and output folder, in one of two modes:

* ``parallel``: ``hydra/launcher=joblib hydra.launcher.n_jobs=2 trainer.num_threads=1`` — two
  one-thread jobs at a time in reused worker processes (start-up paid once per worker);
* ``serial``: the basic launcher, one job at a time with torch's default threads (one per core).

Within a sweep the images are decoded once and the training session's descriptors computed once
(the appearance strategies share them through the feature cache). Each round runs the script
block and the vpcframe sweeps back to back, the order rotating between rounds. Reports the
wall and CPU time of each block and the ratios vpcframe / script, and SR@5 per strategy (mean
over the seeds) on both sides.

Usage::

    python bench/bench_sweep.py --images 2000 --rounds 1 --modes parallel,serial
    python bench/bench_sweep.py --images 300 --epochs 1 --rounds 1   # a quick check
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

from bench_end_to_end import LAST_COUNTERS, job_env_and_store, make_world, matched_overrides, run_measured
from machine import machine_line

REPO = Path(__file__).resolve().parents[1]
STRATEGIES = ("location", "time", "time_appearance", "location_appearance")
MODES = {
    "parallel": ["hydra/launcher=joblib", "hydra.launcher.n_jobs=2", "trainer.num_threads=1"],
    "serial": [],
}


def run_script_block(args, root: Path, work: Path, env: dict) -> dict:
    """The script once per (strategy, seed), back to back: totals and per-job SR@5."""
    wall = cpu = rss = pss = 0.0
    sr: dict[str, list[float]] = {}
    for strategy in args.strategies:
        for seed in args.seeds:
            job = work / f"peer-{strategy}-{seed}"
            shutil.rmtree(job, ignore_errors=True)
            job.mkdir(parents=True)
            cmd = [args.python, str(REPO / "bench" / "peer_script.py"), "--root", str(root),
                   "--strategy", strategy, "--K", str(args.K), "--epochs", str(args.epochs),
                   "--seed", str(seed), "--out", str(job / "result.json")]
            w, r, c, rc = run_measured(cmd, env, job / "log.txt")
            if rc != 0:
                raise SystemExit(f"script {strategy} seed {seed} failed (rc {rc}): {job / 'log.txt'}")
            wall, cpu, rss = wall + w, cpu + c, max(rss, r)
            pss = max(pss, LAST_COUNTERS["pss_gib"])
            result = json.loads((job / "result.json").read_text().splitlines()[-1])
            sr.setdefault(strategy, []).append(result["sr_top5"])
            print(f"  script {strategy} seed {seed}: {w:.0f}s SR@5 {result['sr_top5']:.3f}", flush=True)
    return {"wall": wall, "cpu": cpu, "rss_gib": rss, "pss_gib": pss, "sr5": sr}


def run_vpcframe_sweep(args, mode: str, root: Path, work: Path, env: dict) -> dict:
    job = work / f"vpcframe-{mode}"
    shutil.rmtree(job, ignore_errors=True)
    job.mkdir(parents=True)
    store = work / "mlflow.db"
    cmd = [args.python, "-c", "from vpcframe.cli.app import main; main()", "-m",
           *matched_overrides(root, args.K, args.epochs, job, store), f"strategy.K={args.K}",
           f"strategy={','.join(args.strategies)}", f"seed={','.join(map(str, args.seeds))}",
           f"hydra.sweep.dir={job}/sweep", *MODES[mode]]
    wall, rss, cpu, rc = run_measured(cmd, env, job / "log.txt")
    pss = LAST_COUNTERS["pss_gib"]
    if rc != 0:
        raise SystemExit(f"vpcframe {mode} sweep failed (rc {rc}); see {job / 'log.txt'}")
    sr: dict[str, list[float]] = {}
    for metrics_file in sorted((job / "sweep").glob("*/metrics.json")):
        cfg = (metrics_file.parent / ".hydra" / "overrides.yaml").read_text()
        strategy = next(s for s in sorted(args.strategies, key=len, reverse=True)
                        if f"strategy={s}\n" in cfg + "\n")
        sr.setdefault(strategy, []).append(json.loads(metrics_file.read_text())["test/sr_top5"])
    n = sum(len(v) for v in sr.values())
    if n != len(args.strategies) * len(args.seeds):
        raise SystemExit(f"vpcframe {mode} sweep wrote {n} metrics.json files; see {job}")
    print(f"  vpcframe {mode}: {wall:.0f}s", flush=True)
    return {"wall": wall, "cpu": cpu, "rss_gib": rss, "pss_gib": pss, "sr5": sr}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--images", type=int, default=2000, help="images per session")
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--modes", default="parallel", help=f"comma list of {', '.join(MODES)}")
    ap.add_argument("--strategies", default=",".join(STRATEGIES))
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--K", type=int, default=100)
    ap.add_argument("--epochs", type=int, default=2)
    ap.add_argument("--work", type=Path, default=Path(tempfile.gettempdir()) / "vpcframe-sweep")
    ap.add_argument("--out", type=Path, default=REPO / "bench" / "sweep.md")
    ap.add_argument("--python", default=sys.executable)
    args = ap.parse_args()
    args.strategies = args.strategies.split(",")
    args.seeds = [int(s) for s in args.seeds.split(",")]
    modes = args.modes.split(",")
    unknown = [m for m in modes if m not in MODES]
    if unknown:
        raise SystemExit(f"--modes: unknown {unknown}; expected some of {', '.join(MODES)}")
    args.work.mkdir(parents=True, exist_ok=True)
    root = make_world(args.work, args.images)
    env, _ = job_env_and_store(args.work)
    started, load0 = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), os.getloadavg()[0]
    rounds = []
    for r in range(args.rounds):
        blocks = ["script", *modes]
        blocks = blocks[r % len(blocks):] + blocks[:r % len(blocks)]
        out = {}
        for block in blocks:
            print(f"round {r}: {block}", flush=True)
            out[block] = (run_script_block(args, root, args.work, env) if block == "script"
                          else run_vpcframe_sweep(args, block, root, args.work, env))
        rounds.append(out)
        (args.work / "sweep_results.json").write_text(json.dumps(rounds, indent=1))
    write(args, modes, rounds, started, load0, os.getloadavg()[0])


def write(args, modes, rounds, started, load0, load1) -> None:
    jobs = len(args.strategies) * len(args.seeds)
    lines = [
        f"# A {jobs}-job sweep against the plain script run {jobs} times (`bench/bench_sweep.py`)", "",
        f"{machine_line()}; {started}; load average before/after {load0:.1f} / {load1:.1f}. "
        f"{jobs} jobs: strategies {', '.join(args.strategies)} × seeds "
        f"{', '.join(map(str, args.seeds))}; {args.images} images per session, K={args.K}, "
        f"{args.epochs} epochs, the settings of `bench/bench_end_to_end.py`; cold caches.", "",
        "*peak RSS*: the most the process tree's VmRSS summed to (a page its processes share, "
        "such as torch's code, counts once per process); *peak PSS*: the same with each shared "
        "page divided among them, i.e. the memory the tree held (sampled once a second).", "",
        "| round | what | wall s | CPU s | peak RSS GiB | peak PSS GiB | wall ratio (target ≤ 0.70) "
        "| CPU ratio |",
        "|---|---|---|---|---|---|---|---|",
    ]
    ratios: dict[str, list[float]] = {m: [] for m in modes}
    for r, out in enumerate(rounds):
        base = out["script"]
        lines.append(f"| {r} | script ×{jobs} | {base['wall']:.0f} | {base['cpu']:.0f} | "
                     f"{base['rss_gib']:.2f} | {base.get('pss_gib', float('nan')):.2f} | – | – |")
        for m in modes:
            v = out[m]
            ratios[m].append(v["wall"] / base["wall"])
            lines.append(f"| {r} | vpcframe {m} | {v['wall']:.0f} | {v['cpu']:.0f} | "
                         f"{v['rss_gib']:.2f} | {v.get('pss_gib', float('nan')):.2f} | "
                         f"{ratios[m][-1]:.2f} | {v['cpu'] / base['cpu']:.2f} |")
    lines += ["", "Median wall ratio: " + ", ".join(
        f"{m} **{statistics.median(v):.2f}**" for m, v in ratios.items()) + ".", "",
        "SR@5 per strategy, mean over the seeds (last round):", "",
        "| strategy | script | " + " | ".join(f"vpcframe {m}" for m in modes) + " |",
        "|---|---|" + "---|" * len(modes)]
    last = rounds[-1]
    for s in args.strategies:
        cells = [f"{statistics.mean(last[b]['sr5'][s]):.3f}" for b in ["script", *modes]]
        lines.append(f"| {s} | " + " | ".join(cells) + " |")
    lines += ["", f"Command: `python bench/bench_sweep.py {' '.join(sys.argv[1:])}`", ""]
    text = "\n".join(lines)
    args.out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
