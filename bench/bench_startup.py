"""Fixed costs of a vpcframe process: the job's imports, garbage collection and exit, and the
wall time of the light commands.

1. **Job imports and exit**, with and without the collector policy of
   ``vpcframe/cli/interpreter.py``, in fresh interpreters, alternating, ``--rounds`` times:
   the modules ``run_job`` imports (``vpcframe.pipeline`` and the tracking modules, hence torch,
   Lightning, torchmetrics), then MLflow's SQLAlchemy store (as a run start opens it), then the
   process ends. Reported: import seconds, seconds spent in collections (``gc.callbacks``), and
   seconds from the last statement to the end of the process (interpreter shutdown).
2. **Light commands**: ``vpcframe --cfg job``, ``vpcframe --help`` and ``vpcframe-plugins``,
   wall seconds (median of ``--rounds``); none imports torch (``tests/core/test_imports.py``).

Usage::

    python bench/bench_startup.py --rounds 5 --out bench/startup.md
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

REPO = Path(__file__).resolve().parents[1]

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
def job_imports():
    import vpcframe.pipeline, vpcframe.tracking.completed, vpcframe.tracking.recorder
    import vpcframe.tracking.mlflow_run, vpcframe.training.checkpoints
if sys.argv[1] == "policy":
    from vpcframe.cli import interpreter
    with interpreter.long_lived_imports():
        job_imports()
else:
    job_imports()
import mlflow.store.tracking.sqlalchemy_store  # opened when the run starts
imports = time.perf_counter() - t0
sys.stdout.write(json.dumps({"imports": imports, "gc": spent[0], "objects": len(gc.get_objects()),
                             "end": time.time()}))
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


def command_wall(argv: list[str], env: dict) -> float:
    t0 = time.perf_counter()
    subprocess.run(argv, env=env, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                   check=True)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--out", type=Path, default=REPO / "bench" / "startup.md")
    args = ap.parse_args()
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")])
    load_before = os.getloadavg()[0]

    rows: dict[str, list[dict]] = {"plain": [], "policy": []}
    for r in range(args.rounds):
        for variant in (("plain", "policy") if r % 2 == 0 else ("policy", "plain")):
            rows[variant].append(job_process(variant, env))
            print(variant, {k: round(v, 2) for k, v in rows[variant][-1].items()}, flush=True)

    bin_dir = Path(sys.executable).parent
    commands = {
        "vpcframe --cfg job": [str(bin_dir / "vpcframe"), "--cfg", "job"],
        "vpcframe --help": [str(bin_dir / "vpcframe"), "--help"],
        "vpcframe-plugins": [str(bin_dir / "vpcframe-plugins")],
    }
    walls = {name: statistics.median(command_wall(argv, env) for _ in range(args.rounds))
             for name, argv in commands.items()}
    load_after = os.getloadavg()[0]

    def med(variant: str, key: str) -> float:
        return statistics.median(row[key] for row in rows[variant])

    lines = [
        "# Fixed costs of a vpcframe process (`bench/bench_startup.py`)",
        "",
        f"Command: `python bench/bench_startup.py --rounds {args.rounds}`. "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load average before/after "
        f"{load_before:.1f} / {load_after:.1f} ({os.cpu_count()} cores). Medians of "
        f"{args.rounds} fresh interpreters per variant, alternating.",
        "",
        "## The job's imports, collections and exit",
        "",
        "*plain*: the modules `run_job` imports, imported as is; *policy*: the same inside "
        "`vpcframe.cli.interpreter.long_lived_imports()` (no collections while importing, then "
        "`gc.freeze()`, and again at exit). *exit*: from the last statement to the end of the "
        "process.",
        "",
        "| variant | imports s | in collections s | exit s "
        "| objects the collector tracks (frozen ones not counted) |",
        "|---|---|---|---|---|",
    ]
    for variant in ("plain", "policy"):
        lines.append(f"| {variant} | {med(variant, 'imports'):.2f} | {med(variant, 'gc'):.2f} | "
                     f"{med(variant, 'exit'):.2f} | {med(variant, 'objects'):.0f} |")
    saved = (med("plain", "imports") + med("plain", "exit")) - (
        med("policy", "imports") + med("policy", "exit"))
    lines += ["", f"Saved per process by the policy (imports + exit): **{saved:.2f} s**.", "",
              "## Light commands (wall seconds, median)", "", "| command | wall s |", "|---|---|"]
    lines += [f"| `{name}` | {wall:.2f} |" for name, wall in walls.items()]
    args.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
