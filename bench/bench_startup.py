"""Fixed costs of a vpcframe process: the job's imports, garbage collection and exit, and the
wall time of the light commands.

1. **Job imports and exit**, with and without the collector policy of
   ``vpcframe/cli/interpreter.py``, in fresh interpreters, alternating, ``--rounds`` times:
   the modules ``run_job`` imports (``vpcframe.pipeline`` and the tracking modules, hence
   MLflow), then MLflow's SQLAlchemy store (as a run start opens it), then the training
   libraries a job imports after loading its sessions (torch, Lightning, torchmetrics:
   ``vpcframe/training/late_imports.py``), then the process ends. Reported: import seconds,
   seconds spent in collections (``gc.callbacks``) during the first, the training libraries'
   seconds, and seconds from the last statement to the end of the process (shutdown).
2. **A job's start-up**: a real job (the tiny synthetic world, caches and store warm, as on a
   user's second run; one epoch over 25 % of the batches, no plots), seconds from the process
   start to its ``[1/7] load sessions`` line (issue #25: ``≤ 3 s``), to ``[2/7]`` and to its end;
   with ``--baseline PATH`` the same job from another checkout (e.g. a worktree of an earlier
   commit), alternating, for the ratio.
3. **Light commands**: ``vpcframe --cfg job``, ``vpcframe --help`` and ``vpcframe-plugins``,
   wall seconds (median of ``--rounds``; with ``--baseline``, alternating with that checkout's,
   and their ratio); none imports torch (``tests/core/test_imports.py``).

Usage::

    python bench/bench_startup.py --rounds 5 --out bench/startup.md
    git worktree add /tmp/before HEAD~1
    python bench/bench_startup.py --rounds 5 --baseline /tmp/before
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from machine import machine_line

REPO = Path(__file__).resolve().parents[1]
STAGE = re.compile(r"\[(\d)/7\] ")

_CHILD = r"""
import gc, json, sys, time
spent = [0.0]
start = [0.0]
def on_gc(phase, info):
    if phase == "start":
        start[0] = time.perf_counter()
    else:
        spent[0] += time.perf_counter() - start[0]
gc.callbacks.append(on_gc)
t0 = time.perf_counter()
def job_imports():  # what a job imports before its first stage
    import vpcframe.pipeline, vpcframe.tracking.completed, vpcframe.tracking.recorder
    import vpcframe.tracking.mlflow_run, vpcframe.training.job_checkpoints
if sys.argv[1] == "policy":
    from vpcframe.cli import interpreter
    with interpreter.long_lived_imports():
        job_imports()
else:
    job_imports()
import mlflow.store.tracking.sqlalchemy_store  # opened when the run starts
imports = time.perf_counter() - t0
gc_before_late = spent[0]
from vpcframe.pipeline import TRAINING_IMPORTS  # what the job imports after load sessions
from vpcframe.training.late_imports import import_training_libraries
late = import_training_libraries(TRAINING_IMPORTS)
sys.stdout.write(json.dumps({"imports": imports, "gc": gc_before_late, "late": late,
                             "objects": len(gc.get_objects()), "end": time.time()}))
sys.stdout.flush()
"""


def job_process(variant: str, env: dict) -> dict:
    """One fresh interpreter: import, report, exit; adds ``exit`` (shutdown seconds)."""
    proc = subprocess.Popen([sys.executable, "-c", _CHILD, variant], stdout=subprocess.PIPE,
                            env=env, cwd=REPO)
    out = proc.stdout.read()
    proc.wait()
    ended = time.time()
    if proc.returncode != 0:
        raise SystemExit(f"child ({variant}) failed with rc {proc.returncode}")
    row = json.loads(out)
    row["exit"] = ended - row.pop("end")
    return row


def checkout_env(checkout: Path, base: dict) -> dict:
    """``base`` with ``checkout``'s package and synthetic plugin first on ``PYTHONPATH``."""
    return dict(base, PYTHONPATH=os.pathsep.join(
        [str(checkout), str(checkout / "plugins" / "vpcframe-synthetic" / "src"),
         os.environ.get("PYTHONPATH", "")]))


def job_startup(checkout: Path, work: Path) -> dict:
    """One tiny synthetic job run from ``checkout`` (its package first on ``PYTHONPATH``), its
    outputs, cache and store under ``work``: seconds from the process start to its ``[1/7]``
    and ``[2/7]`` lines (read from its output as they come) and to its end."""
    bin_dir = Path(sys.executable).parent
    env = checkout_env(checkout, dict(os.environ, MPLBACKEND="Agg"))
    env.pop("MLFLOW_TRACKING_URI", None)
    argv = [str(bin_dir / "vpcframe"), "dataset=synthetic", "dataset.preset=tiny",
            "trainer.max_epochs=1", "trainer.limit_train_batches=0.25",
            "trainer.enable_progress_bar=false", "plots.enabled=false",
            f"paths.outputs={work / 'outputs'}", f"paths.cache={work / 'cache'}"]
    t0 = time.perf_counter()
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=env, cwd=work)
    marks: dict[str, float] = {}
    for line in proc.stdout:
        found = STAGE.search(line)
        if found and f"stage {found.group(1)}" not in marks:
            marks[f"stage {found.group(1)}"] = time.perf_counter() - t0
    if proc.wait() != 0:
        raise SystemExit(f"the job from {checkout} failed with rc {proc.returncode}")
    marks["end"] = time.perf_counter() - t0
    return marks


def command_wall(argv: list[str], env: dict) -> float:
    t0 = time.perf_counter()
    subprocess.run(argv, env=env, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                   check=True)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--out", type=Path, default=REPO / "bench" / "startup.md")
    ap.add_argument("--baseline", type=Path, default=None,
                    help="another checkout whose job start-up to measure alternately")
    ap.add_argument("--work", type=Path, default=Path(tempfile.gettempdir()) / "vpcframe-startup")
    args = ap.parse_args()
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")])
    load_before = os.getloadavg()[0]

    rows: dict[str, list[dict]] = {"plain": [], "policy": []}
    for r in range(args.rounds):
        for variant in (("plain", "policy") if r % 2 == 0 else ("policy", "plain")):
            rows[variant].append(job_process(variant, env))
            print(variant, {k: round(v, 2) for k, v in rows[variant][-1].items()}, flush=True)

    checkouts = {"this checkout": REPO, **({"baseline": args.baseline} if args.baseline else {})}
    jobs: dict[str, list[dict]] = {name: [] for name in checkouts}
    for name, checkout in checkouts.items():  # warm-up: the world, the caches, the store
        (args.work / name).mkdir(parents=True, exist_ok=True)
        job_startup(checkout, args.work / name)
    for r in range(args.rounds):
        for name in (list(checkouts) if r % 2 == 0 else list(checkouts)[::-1]):
            jobs[name].append(job_startup(checkouts[name], args.work / name))
            print(name, {k: round(v, 2) for k, v in jobs[name][-1].items()}, flush=True)

    bin_dir = Path(sys.executable).parent
    commands = {
        "vpcframe --cfg job": [str(bin_dir / "vpcframe"), "--cfg", "job"],
        "vpcframe --help": [str(bin_dir / "vpcframe"), "--help"],
        "vpcframe-plugins": [str(bin_dir / "vpcframe-plugins")],
    }
    envs = {name: checkout_env(checkout, env) for name, checkout in checkouts.items()}
    command_walls: dict[str, dict[str, list[float]]] = {
        command: {name: [] for name in checkouts} for command in commands}
    for r in range(args.rounds):
        for name in (list(checkouts) if r % 2 == 0 else list(checkouts)[::-1]):
            for command, argv in commands.items():
                command_walls[command][name].append(command_wall(argv, envs[name]))
    walls = {command: {name: statistics.median(times) for name, times in by_checkout.items()}
             for command, by_checkout in command_walls.items()}
    load_after = os.getloadavg()[0]

    def med(variant: str, key: str) -> float:
        return statistics.median(row[key] for row in rows[variant])

    lines = [
        "# Fixed costs of a vpcframe process (`bench/bench_startup.py`)",
        "",
        f"Command: `python bench/bench_startup.py --rounds {args.rounds}"
        f"{' --baseline ' + str(args.baseline) if args.baseline else ''}`. "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load average before/after "
        f"{load_before:.1f} / {load_after:.1f}; {machine_line()}. Medians of "
        f"{args.rounds} fresh interpreters per variant, alternating.",
        "",
        "## The job's imports, collections and exit",
        "",
        "*plain*: the modules a job imports before its first stage, imported as is; *policy*: "
        "the same inside `vpcframe.cli.interpreter.long_lived_imports()` (no collections while "
        "importing, then `gc.freeze()`, and again at exit). *training libraries*: then "
        "`vpcframe.pipeline.TRAINING_IMPORTS` (torch, Lightning, the stages on them) through "
        "`vpcframe.training.late_imports` (a job does this once its sessions are loaded). "
        "*exit*: from the last statement to the end of the process.",
        "",
        "| variant | imports s | in collections s | training libraries s | exit s "
        "| objects the collector tracks (frozen ones not counted) |",
        "|---|---|---|---|---|---|",
    ]
    for variant in ("plain", "policy"):
        lines.append(f"| {variant} | {med(variant, 'imports'):.2f} | {med(variant, 'gc'):.2f} | "
                     f"{med(variant, 'late'):.2f} | {med(variant, 'exit'):.2f} | "
                     f"{med(variant, 'objects'):.0f} |")
    saved = (med("plain", "imports") + med("plain", "exit")) - (
        med("policy", "imports") + med("policy", "exit"))
    lines += ["", f"Saved per process by the policy (imports + exit): **{saved:.2f} s**.", "",
              "## A job's start-up (process start to its first stage)", "",
              "The tiny synthetic world, caches and store warm, 1 epoch over 25 % of the batches, "
              "no plots; seconds from the process start (median over the rounds; target for "
              "`[1/7]`: ≤ 3 s).", "",
              "| checkout | `[1/7] load sessions` s | `[2/7]` s | end s |", "|---|---|---|---|"]
    for name, checkout in checkouts.items():
        marks = {k: statistics.median(row[k] for row in jobs[name]) for k in jobs[name][0]}
        lines.append(f"| {name} (`{checkout}`) | {marks['stage 1']:.2f} | "
                     f"{marks.get('stage 2', float('nan')):.2f} | {marks['end']:.2f} |")
    if args.baseline:
        ratio = statistics.median(row["stage 1"] for row in jobs["this checkout"]) / \
            statistics.median(row["stage 1"] for row in jobs["baseline"])
        ends = [t["end"] / b["end"] for t, b in zip(jobs["this checkout"], jobs["baseline"])]
        lines += ["", f"Start-up, this checkout / baseline: **{ratio:.2f}**; the whole job, "
                  f"median of the rounds' ratios: **{statistics.median(ends):.2f}** "
                  f"({min(ends):.2f}-{max(ends):.2f})."]
    lines += ["", "## Light commands (wall seconds, median"
              f"{', alternating with the baseline' if args.baseline else ''})", ""]
    if args.baseline:
        lines += ["| command | this checkout s | baseline s | ratio |", "|---|---|---|---|"]
        lines += [f"| `{command}` | {wall['this checkout']:.2f} | {wall['baseline']:.2f} | "
                  f"{wall['this checkout'] / wall['baseline']:.2f} |" for command, wall in walls.items()]
    else:
        lines += ["| command | wall s |", "|---|---|"]
        lines += [f"| `{command}` | {wall['this checkout']:.2f} |" for command, wall in walls.items()]
    args.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
