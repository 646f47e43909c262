"""vpcframe end to end against the plain script (``bench/peer_script.py``), back to back.

1. Generates an NCLT-layout tree with the synthetic world's writer (``--images`` per session,
   ``default`` campus) once, under ``--work``.
2. For each round and each strategy (``location`` and ``time_appearance`` by default), runs
   the peer script and ``vpcframe dataset=nclt ...`` one after the other (the order alternates
   between rounds), with matched settings: K=100, 2 epochs, batch 32, no augmentation, no
   validation split, AdamW with the backbone at 0.1× lr, EfficientNet-Lite0 at 128²,
   metrics SR and NSR, no plots; round ``r`` uses seed ``--seeds[r]`` on both sides (default
   0, 1, 2, ...: the wall ratio of a round compares one seed, and SR@5 over the rounds says
   whether the two programs agree within seed noise). Each vpcframe run gets an empty cache
   and output folder (it decodes the images and computes features like the script does) and logs to one
   shared SQLite MLflow store under ``--work``, created before the first round (a user's
   ``outputs/mlflow.db`` exists after the first run; creating it costs ~6 s once).
3. Records wall time and peak RSS of the whole process tree (``/proc`` polled every 0.1 s:
   the sum of VmRSS over the process and its descendants), the per-stage seconds (the
   script's JSON; vpcframe's ``[i/7] stage (t=...)`` log lines) and SR@5.

Writes ``bench/end_to_end.md`` (``--out``) with the ratios vpcframe / script.

Usage::

    python bench/bench_end_to_end.py --images 2000 --rounds 3
    python bench/bench_end_to_end.py --images 300 --rounds 1 --epochs 1   # a quick check
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
TRAIN_DATE, TEST_DATE = "2012-03-31", "2012-08-04"
STAGE_LINE = re.compile(r"\[(\d)/7\] (.+?) \(t=(\d+)s\)")


def make_world(work: Path, images: int) -> Path:
    from vpcframe_synthetic.config import SyntheticConfig
    from vpcframe_synthetic.generate import GenerationParams, ensure_world

    cfg = SyntheticConfig(preset="default", train_images=images, test_images=images,
                          train_date=TRAIN_DATE, test_date=TEST_DATE)
    return ensure_world(GenerationParams.from_config(cfg), work / "worlds", progress=False)


def _tree_rss_kb(root_pid: int) -> int:
    """Sum of VmRSS (kB) of ``root_pid`` and all its descendants."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                ppid = int(f.read().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue
        children.setdefault(ppid, []).append(int(entry))
    total, todo = 0, [root_pid]
    while todo:
        pid = todo.pop()
        todo.extend(children.get(pid, []))
        try:
            with open(f"/proc/{pid}/status") as f:
                for line in f:
                    if line.startswith("VmRSS:"):
                        total += int(line.split()[1])
                        break
        except OSError:
            pass
    return total


def run_measured(cmd: list[str], env: dict, log_path: Path) -> tuple[float, float, float, int]:
    """``(wall seconds, peak tree RSS GiB, CPU seconds, returncode)``; output goes to
    ``log_path``. CPU seconds: user + system time of the process and the descendants it waited
    for (``wait4``'s resource usage), which depends less on other work sharing the machine
    than the wall time does."""
    with open(log_path, "w") as log:
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env, cwd=log_path.parent)
        peak = 0
        while True:
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid == proc.pid:
                break
            peak = max(peak, _tree_rss_kb(proc.pid))
            time.sleep(0.1)
        wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    return wall, peak / 2**20, usage.ru_utime + usage.ru_stime, proc.returncode


def vpcframe_stages(text: str, wall: float) -> dict[str, float]:
    marks = [(m.group(2), float(m.group(3))) for m in STAGE_LINE.finditer(text)]
    done = re.search(r"done in (\d+)s", text)
    end = float(done.group(1)) if done else None
    out = {}
    for (name, t), nxt in zip(marks, marks[1:] + [("end", end)]):
        if nxt[1] is not None:
            out[name] = nxt[1] - t
    out["outside the stages"] = wall - (end or 0.0)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--images", type=int, default=2000, help="images per session")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--strategies", default="location,time_appearance")
    ap.add_argument("--K", type=int, default=100)
    ap.add_argument("--epochs", type=int, default=2)
    ap.add_argument("--work", type=Path, default=Path(tempfile.gettempdir()) / "vpcframe-e2e")
    ap.add_argument("--out", type=Path, default=REPO / "bench" / "end_to_end.md")
    ap.add_argument("--python", default=sys.executable)
    ap.add_argument("--seeds", type=int, nargs="+", default=None,
                    help="seed of each round (default: 0 .. rounds-1)")
    args = ap.parse_args()
    args.seeds = args.seeds or list(range(args.rounds))
    if len(args.seeds) != args.rounds:
        raise SystemExit(f"--seeds: expected {args.rounds} seeds (one per round), got {len(args.seeds)}")
    args.work.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    root = make_world(args.work, args.images)
    print(f"world at {root} ({time.perf_counter() - t0:.0f}s)", flush=True)
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")])
    env.pop("MLFLOW_TRACKING_URI", None)
    vpc_bin = [args.python, "-c", "from vpcframe.cli.app import main; main()"]
    store = args.work / "mlflow.db"
    from mlflow.tracking import MlflowClient

    MlflowClient(f"sqlite:///{store}").search_experiments()  # creates the tables once
    results: list[dict] = []
    load_before = os.getloadavg()
    for r in range(args.rounds):
        seed = args.seeds[r]
        for strategy in args.strategies.split(","):
            order = ["peer", "vpcframe"] if r % 2 == 0 else ["vpcframe", "peer"]
            for who in order:
                job = args.work / f"{who}-{strategy}-r{r}"
                shutil.rmtree(job, ignore_errors=True)
                job.mkdir(parents=True)
                if who == "peer":
                    cmd = [args.python, str(REPO / "bench" / "peer_script.py"), "--root", str(root),
                           "--strategy", strategy, "--K", str(args.K), "--epochs", str(args.epochs),
                           "--seed", str(seed), "--out", str(job / "result.json")]
                else:
                    cmd = vpc_bin + [
                        "dataset=nclt", f"dataset.root={root}", f"dataset.train_date={TRAIN_DATE}",
                        f"dataset.test_date={TEST_DATE}", f"strategy={strategy}", f"strategy.K={args.K}",
                        f"trainer.max_epochs={args.epochs}", "data.batch_size=32", "data.augment=false",
                        "data.val_fraction=0", "model.optimizer=adamw", "model.backbone_lr_scale=0.1",
                        f"seed={seed}", "plots.enabled=false", "metrics=[sr,nsr]",
                        "trainer.enable_progress_bar=false", f"paths.outputs={job}/outputs",
                        f"tracking.uri=sqlite:///{store}",
                        f"hydra.run.dir={job}/run",
                    ]
                wall, rss, cpu, rc = run_measured(cmd, env, job / "log.txt")
                text = (job / "log.txt").read_text()
                if rc != 0:
                    raise SystemExit(f"{who} {strategy} failed (rc {rc}); see {job / 'log.txt'}:\n"
                                     + text[-3000:])
                if who == "peer":
                    res = json.loads((job / "result.json").read_text().splitlines()[-1])
                    stages, sr5 = res["stages"], res["sr_top5"]
                    stages["outside the stages"] = wall - sum(stages.values())
                else:
                    stages = vpcframe_stages(text, wall)
                    metrics = json.loads(next((job / "run").glob("metrics.json")).read_text())
                    sr5 = metrics["test/sr_top5"]
                row = {"round": r, "seed": seed, "strategy": strategy, "who": who, "wall": wall,
                       "cpu": cpu, "rss_gib": rss, "sr5": sr5, "stages": stages}
                results.append(row)
                print(json.dumps(row), flush=True)
    load_after = os.getloadavg()
    (args.work / "results.json").write_text(json.dumps(results, indent=1))
    write_report(args, results, load_before, load_after)


def _mean_std(values: list[float]) -> str:
    if len(values) < 2:
        return f"{values[0]:.3f}"
    return f"{statistics.mean(values):.3f} ± {statistics.stdev(values):.3f}"


def write_report(args, results, load_before, load_after) -> None:
    lines = [
        "# End to end: vpcframe vs a plain script (`bench/bench_end_to_end.py`)",
        "",
        f"Synthetic campus written in the NCLT layout, {args.images} images per session, read "
        f"with `dataset=nclt`; K={args.K}, {args.epochs} epochs, batch 32, no augmentation, no "
        "val split, AdamW (backbone 0.1× lr), EfficientNet-Lite0 at 128², metrics SR "
        f"and NSR, no plots; cold caches for both. {args.rounds} round(s), order alternating, "
        f"seeds {' '.join(map(str, args.seeds))} (one a round, the same on both sides). "
        f"Load average before/after: {load_before[0]:.1f} / {load_after[0]:.1f} (2 cores).",
        "",
        "| strategy | round | seed | script wall s | vpcframe wall s | wall ratio | CPU ratio "
        "| script peak RSS GiB | vpcframe peak RSS GiB | RSS ratio | script SR@5 | vpcframe SR@5 |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    summary, quality = [], []
    for strategy in args.strategies.split(","):
        walls, cpus, rsss, sr_peer, sr_vpc = [], [], [], [], []
        for r in range(args.rounds):
            p, v = (next(x for x in results if x["strategy"] == strategy and x["round"] == r
                         and x["who"] == who) for who in ("peer", "vpcframe"))
            walls.append(v["wall"] / p["wall"])
            rsss.append(v["rss_gib"] / p["rss_gib"])
            cpus.append(v["cpu"] / p["cpu"] if p.get("cpu") and v.get("cpu") else float("nan"))
            sr_peer.append(p["sr5"])
            sr_vpc.append(v["sr5"])
            lines.append(f"| {strategy} | {r} | {p.get('seed', 0)} | {p['wall']:.0f} | {v['wall']:.0f} | "
                         f"{walls[-1]:.2f} | {cpus[-1]:.2f} | "
                         f"{p['rss_gib']:.2f} | {v['rss_gib']:.2f} | {rsss[-1]:.2f} | "
                         f"{p['sr5']:.3f} | {v['sr5']:.3f} |")
        summary.append(f"| {strategy} | {statistics.median(walls):.2f} | {statistics.median(cpus):.2f} | "
                       f"{statistics.median(rsss):.2f} |")
        quality.append(f"| {strategy} | {_mean_std(sr_peer)} | {_mean_std(sr_vpc)} | "
                       f"{statistics.mean(sr_vpc) - statistics.mean(sr_peer):+.3f} |")
    lines += ["", "Median ratios (vpcframe / script; targets ≤ 1.10 wall, ≤ 1.20 RSS):", "",
              "| strategy | wall | CPU time | peak RSS |", "|---|---|---|---|", *summary, "",
              "SR@5 over the rounds' seeds (mean ± sample std; the programs draw different random "
              "streams, so only the spread over seeds says whether a difference is noise):", "",
              "| strategy | script SR@5 | vpcframe SR@5 | difference |", "|---|---|---|---|",
              *quality, "",
              "Per-stage seconds (round 0):", ""]
    for x in results:
        if x["round"] == 0:
            st = ", ".join(f"{k} {v:.0f}" for k, v in x["stages"].items())
            lines.append(f"* {x['strategy']}, {x['who']}: {st}")
    lines += ["", f"Command: `python bench/bench_end_to_end.py --images {args.images} --rounds "
              f"{args.rounds} --epochs {args.epochs} --strategies {args.strategies} "
              f"--seeds {' '.join(map(str, args.seeds))}`"]
    text = "\n".join(lines) + "\n"
    print(text)
    args.out.write_text(text)


if __name__ == "__main__":
    main()
