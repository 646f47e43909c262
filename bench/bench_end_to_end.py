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
   the sum of VmRSS over the process and its descendants; and, once a second, the sum of
   their PSS, which counts a page the processes share once), the per-stage seconds (the
   script's JSON; vpcframe's ``[i/7] stage (t=...)`` log lines) and SR@5.

Writes ``bench/end_to_end.md`` (``--out``) with the ratios vpcframe / script.

Usage::

    python bench/bench_end_to_end.py --images 2000 --rounds 3
    python bench/bench_end_to_end.py --images 300 --rounds 1 --epochs 1   # a quick check
"""

from __future__ import annotations

import argparse
import datetime as dt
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

from machine import machine_line, speed_probe

REPO = Path(__file__).resolve().parents[1]
TRAIN_DATE, TEST_DATE = "2012-03-31", "2012-08-04"
STAGE_LINE = re.compile(r"\[(\d)/7\] (.+?) \(t=(\d+)s\)")


def make_world(work: Path, images: int) -> Path:
    from vpcframe_synthetic.config import SyntheticConfig
    from vpcframe_synthetic.generate import GenerationParams, ensure_world

    cfg = SyntheticConfig(preset="default", train_images=images, test_images=images,
                          train_date=TRAIN_DATE, test_date=TEST_DATE)
    return ensure_world(GenerationParams.from_config(cfg), work / "worlds", progress=False)


def matched_overrides(root: Path, K: int, epochs: int, job: Path, store: Path) -> list[str]:
    """vpcframe overrides matching ``bench/peer_script.py``'s settings (strategy, K and seed
    left to the caller): the NCLT-layout tree at ``root``, outputs under ``job``, ``store``."""
    return [
        "dataset=nclt", f"dataset.root={root}", f"dataset.train_date={TRAIN_DATE}",
        f"dataset.test_date={TEST_DATE}", f"trainer.max_epochs={epochs}", "data.batch_size=32",
        "data.augment=false", "data.val_fraction=0", "model.optimizer=adamw",
        "model.backbone_lr_scale=0.1", "plots.enabled=false", "metrics=[sr,nsr]",
        "trainer.enable_progress_bar=false", f"paths.outputs={job}/outputs",
        f"tracking.uri=sqlite:///{store}",
    ]


def job_env_and_store(work: Path) -> tuple[dict, Path]:
    """The environment the benchmarked programs run in (this checkout first on ``PYTHONPATH``,
    no ``MLFLOW_TRACKING_URI``) and the shared SQLite store ``work/mlflow.db``, its tables
    created once here (a user's ``outputs/mlflow.db`` exists after the first run)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")])
    env.pop("MLFLOW_TRACKING_URI", None)
    from mlflow.tracking import MlflowClient

    store = work / "mlflow.db"
    MlflowClient(f"sqlite:///{store}").search_experiments()
    return env, store


def _tree_pids(root_pid: int) -> list[int]:
    """``root_pid`` and all its descendants."""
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
    pids, todo = [], [root_pid]
    while todo:
        pid = todo.pop()
        pids.append(pid)
        todo.extend(children.get(pid, []))
    return pids


def _proc_field_kb(path: str, field: str) -> int:
    try:
        with open(path) as f:
            for line in f:
                if line.startswith(field):
                    return int(line.split()[1])
    except OSError:
        pass
    return 0


def _rss_kb(pids: list[int]) -> int:
    """Sum of VmRSS (kB) of ``pids``: pages that several of them share (the libraries' code, a
    memory-mapped cache) count once per process."""
    return sum(_proc_field_kb(f"/proc/{pid}/status", "VmRSS:") for pid in pids)


def _pss_kb(pids: list[int]) -> int:
    """Sum of PSS (kB) of ``pids``: each shared page divided among the processes that map it,
    so the sum is the memory they really hold. Reading ``smaps_rollup`` walks the page tables
    (~4 ms per GiB mapped): sample it sparingly."""
    return sum(_proc_field_kb(f"/proc/{pid}/smaps_rollup", "Pss:") for pid in pids)


#: The last :func:`run_measured` call's ``wait4`` counters: involuntary / voluntary context
#: switches and minor / major page faults of the process and the descendants it waited for;
#: and ``pss_gib``, the peak PSS of its process tree (sampled once a second).
LAST_COUNTERS: dict[str, float] = {}

#: Polls of the process tree between two PSS samples (a poll every 0.1 s).
_PSS_EVERY = 10


def _cpu_jiffies() -> tuple[int, int]:
    """``(steal, all)`` jiffies of the machine so far (``/proc/stat``'s ``cpu`` line): time the
    hypervisor gave this VM's CPUs to someone else, which no program here can control."""
    with open("/proc/stat") as f:
        fields = [int(x) for x in f.readline().split()[1:]]
    return (fields[7] if len(fields) > 7 else 0), sum(fields[:8])


def run_measured(cmd: list[str], env: dict, log_path: Path) -> tuple[float, float, float, int]:
    """``(wall seconds, peak tree RSS GiB, CPU seconds, returncode)``; output goes to
    ``log_path``. CPU seconds: user + system time of the process and the descendants it waited
    for (``wait4``'s resource usage), which depends less on other work sharing the machine
    than the wall time does. Its other counters go to :data:`LAST_COUNTERS`."""
    steal0, all0 = _cpu_jiffies()
    with open(log_path, "w") as log:
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env, cwd=log_path.parent)
        peak = peak_pss = polls = 0
        while True:
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid == proc.pid:
                break
            tree = _tree_pids(proc.pid)
            peak = max(peak, _rss_kb(tree))
            if polls % _PSS_EVERY == 0:
                peak_pss = max(peak_pss, _pss_kb(tree))
            polls += 1
            time.sleep(0.1)
        wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    LAST_COUNTERS.clear()
    steal1, all1 = _cpu_jiffies()
    LAST_COUNTERS.update(nivcsw=usage.ru_nivcsw, nvcsw=usage.ru_nvcsw, minflt=usage.ru_minflt,
                         majflt=usage.ru_majflt, pss_gib=round(peak_pss / 2**20, 3),
                         steal_pct=round(100 * (steal1 - steal0) / max(1, all1 - all0), 1))
    return wall, peak / 2**20, usage.ru_utime + usage.ru_stime, proc.returncode


def vpcframe_stages(text: str, wall: float, started: float) -> dict[str, float]:
    """Seconds per stage from the log's timestamps (ms resolution): ``start-up`` (process start
    at epoch ``started`` to the first stage line), each stage to the next, the last to the
    ``done in`` line, ``after`` (to the process's end, ``wall`` after ``started``)."""
    def stamp(line: str) -> float:
        return dt.datetime.strptime(line[1:24], "%Y-%m-%d %H:%M:%S,%f").timestamp()

    marks = [(m.group(2), stamp(line)) for line in text.splitlines()
             if line.startswith("[") and (m := STAGE_LINE.search(line))]
    done = next((stamp(line) for line in text.splitlines()
                 if line.startswith("[") and re.search(r"done in \d+s", line)), None)
    if not marks or done is None:
        return {"outside the stages": wall}
    out = {"start-up": marks[0][1] - started}
    for (name, t), (_, nxt) in zip(marks, marks[1:] + [("end", done)]):
        out[name] = nxt - t
    out["after"] = started + wall - done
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
    env, store = job_env_and_store(args.work)
    vpc_bin = [args.python, "-c", "from vpcframe.cli.app import main; main()"]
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
                    cmd = vpc_bin + matched_overrides(root, args.K, args.epochs, job, store) + [
                        f"strategy={strategy}", f"strategy.K={args.K}", f"seed={seed}",
                        f"hydra.run.dir={job}/run"]
                probe = speed_probe()
                started = time.time()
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
                    stages = vpcframe_stages(text, wall, started)
                    metrics = json.loads(next((job / "run").glob("metrics.json")).read_text())
                    sr5 = metrics["test/sr_top5"]
                row = {"round": r, "seed": seed, "strategy": strategy, "who": who, "wall": wall,
                       "cpu": cpu, "rss_gib": rss, "sr5": sr5, "stages": stages,
                       "counters": dict(LAST_COUNTERS), "load1": os.getloadavg()[0],
                       "probe_s": probe}
                results.append(row)
                print(json.dumps(row), flush=True)
    load_after = os.getloadavg()
    (args.work / "results.json").write_text(json.dumps(results, indent=1))
    write_report(args, results, load_before, load_after)


def _mean_std(values: list[float]) -> str:
    if len(values) < 2:
        return f"{values[0]:.3f}"
    return f"{statistics.mean(values):.3f} ± {statistics.stdev(values):.3f}"


def spread_lines(args, results) -> list[str]:
    """Spread (max / min wall) of each program over the rounds that ran the same seed, the
    per-stage median seconds, and the context switches and page faults beside them."""
    lines = ["Spread over identical runs (same strategy and seed; max / min wall; target "
             "≤ 1.10 for vpcframe) and medians over those runs:", "",
             "| strategy | seed | program | runs | wall s min–max | spread | median stages s "
             "| involuntary ctx switches | page faults (minor) | CPU steal % | speed probe s |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    keys = sorted({(x["strategy"], x["seed"], x["who"]) for x in results})
    for strategy, seed, who in keys:
        runs = [x for x in results if (x["strategy"], x["seed"], x["who"]) == (strategy, seed, who)]
        if len(runs) < 2:
            continue
        walls = [x["wall"] for x in runs]
        names = list(runs[0]["stages"])
        stages = ", ".join(f"{n} {statistics.median(x['stages'].get(n, 0.0) for x in runs):.0f}"
                           for n in names)
        ctx = [x.get("counters", {}).get("nivcsw", 0) for x in runs]
        flt = [x.get("counters", {}).get("minflt", 0) for x in runs]
        steal = [x.get("counters", {}).get("steal_pct", 0.0) for x in runs]
        probe = [x.get("probe_s", float("nan")) for x in runs]
        lines.append(f"| {strategy} | {seed} | {who} | {len(runs)} | {min(walls):.0f}–{max(walls):.0f} "
                     f"| {max(walls) / min(walls):.2f} | {stages} | {min(ctx)}–{max(ctx)} "
                     f"| {min(flt)}–{max(flt)} | {min(steal):.1f}–{max(steal):.1f} "
                     f"| {min(probe):.2f}–{max(probe):.2f} |")
    return lines + [""] if len(lines) > 3 else []


def write_report(args, results, load_before, load_after) -> None:
    lines = [
        "# End to end: vpcframe vs a plain script (`bench/bench_end_to_end.py`)",
        "",
        f"Synthetic campus written in the NCLT layout, {args.images} images per session, read "
        f"with `dataset=nclt`; K={args.K}, {args.epochs} epochs, batch 32, no augmentation, no "
        "val split, AdamW (backbone 0.1× lr), EfficientNet-Lite0 at 128², metrics SR "
        f"and NSR, no plots; cold caches for both. {args.rounds} round(s), order alternating, "
        f"seeds {' '.join(map(str, args.seeds))} (one a round, the same on both sides). "
        f"Load average before/after: {load_before[0]:.1f} / {load_after[0]:.1f}. "
        f"{machine_line()}.",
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
              *spread_lines(args, results),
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
