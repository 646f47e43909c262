"""Measured result of iterative place discovery (docs/discovery.md): rounds 1 vs 3.

Runs one Hydra multirun of the ``vpcframe`` script with ``discovery.rounds=3`` for each
strategy and seed, then reads the MLflow store back. Round 1 of a ``rounds=3`` run *is* the
``rounds=1`` run of the same seed (same stages, each round's fine-tuning seeded the same way),
so rounds 1 and 3 come from the metric history of one run (``step = round``);
``--check-round1`` also runs ``rounds=1`` for the first seed and strategy and reports whether its
metrics equal round 1's.

    PYTHONPATH=$PWD .venv/bin/python bench/bench_discovery.py run --preset default \\
        --seeds 0 1 2 --out outputs/bench_discovery_default
    PYTHONPATH=$PWD .venv/bin/python bench/bench_discovery.py summarise \\
        --out outputs/bench_discovery_default [more sweep folders ...]

Extra arguments after ``--`` are passed to ``vpcframe`` as overrides (``-- strategy.K=60``);
two sweeps (one per ``--strategies``) can run side by side with a shared ``paths.cache``.

``summarise`` prints a Markdown table: per strategy and round, the class count and SR@5 and
the localization median as mean ± std over the seeds that finished (sample std, ddof=1).
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

STRATEGIES = ("location_appearance", "appearance_graph")
EXPERIMENT = "discovery_bench"
METRICS = (("partition/n_classes", "classes", "{:.0f}"), ("test/sr_top5", "SR@5", "{:.3f}"),
           ("test/sr_top1", "SR@1", "{:.3f}"), ("test/loc_median_m", "loc. median [m]", "{:.1f}"),
           ("discovery/ari_prev", "ARI vs previous round", "{:.3f}"),
           ("partition/place_purity", "place purity", "{:.3f}"),
           ("discovery/feature_place_purity", "k-means purity of the descriptors", "{:.3f}"))


def vpcframe() -> str:
    return shutil.which("vpcframe") or str(Path(sys.executable).with_name("vpcframe"))


def common_overrides(args: argparse.Namespace) -> list[str]:
    out = Path(args.out).resolve()
    return ["dataset=synthetic", f"dataset.preset={args.preset}",
            f"trainer.max_epochs={args.epochs}", f"trainer.num_threads={args.threads}",
            "trainer.enable_progress_bar=false", f"paths.outputs={out}",
            f"tracking.experiment={EXPERIMENT}"] + list(args.extra)


def run(args: argparse.Namespace) -> None:
    # seed first: the sweep varies the last override fastest, so every strategy of seed 0
    # finishes before seed 1 starts (a cut-off sweep still has whole seeds).
    sweep = [f"seed={','.join(map(str, args.seeds))}",
             f"strategy={','.join(args.strategies)}", f"discovery.rounds={args.rounds}",
             f"discovery.warm_start={str(args.warm_start).lower()}"]
    cmd = [vpcframe(), "-m", *sweep, *common_overrides(args)]
    print(" ".join(cmd), flush=True)
    subprocess.run(cmd, check=True)
    if args.check_round1:
        cmd = [vpcframe(), f"seed={args.seeds[0]}", f"strategy={args.strategies[0]}",
               "discovery.rounds=1", *common_overrides(args)]
        print(" ".join(cmd), flush=True)
        subprocess.run(cmd, check=True)


def summarise(args: argparse.Namespace) -> None:
    from mlflow.tracking import MlflowClient

    runs, clients = [], {}
    for out in args.out:
        client = MlflowClient(f"sqlite:///{Path(out).resolve()}/mlflow.db")
        exp = client.get_experiment_by_name(EXPERIMENT)
        for r in client.search_runs([exp.experiment_id]) if exp is not None else []:
            if r.info.status == "FINISHED" and "discovery.rounds" in r.data.params:
                runs.append(r)
                clients[r.info.run_id] = client
    table: dict[tuple[str, str, int], dict[str, list[float]]] = {}
    single: dict[tuple[str, str, str], dict[str, float]] = {}
    for r in runs:
        strategy, seed = r.data.params["strategy.name"], r.data.params["seed"]
        preset = r.data.params.get("dataset.preset", "?")
        rounds = int(r.data.params["discovery.rounds"])
        if rounds == 1:
            single[(preset, strategy, seed)] = r.data.metrics
            continue
        for key, _, _ in METRICS:
            for m in clients[r.info.run_id].get_metric_history(r.info.run_id, key):
                table.setdefault((preset, strategy, m.step), {}).setdefault(key, []).append(m.value)
    head = "| world | strategy | round | seeds | " + " | ".join(name for _, name, _ in METRICS) + " |"
    print(head)
    print("|" + "---|" * (4 + len(METRICS)))
    for (preset, strategy, step), values in sorted(table.items()):
        if step not in (1, args.rounds) and not args.all_rounds:
            continue
        cells = []
        for key, _, fmt in METRICS:
            v = np.asarray(values.get(key, []), dtype=float)
            if len(v) > 1:
                cells.append(f"{fmt.format(v.mean())} ± {fmt.format(v.std(ddof=1))}")
            else:
                cells.append(fmt.format(v.mean()) if len(v) else "–")
        n = len(values.get("test/sr_top5", []))
        print(f"| {preset} | {strategy} | {step} | {n} | " + " | ".join(cells) + " |")
    for (preset, strategy, seed), metrics in sorted(single.items()):
        match = [r for r in runs if r.data.params["strategy.name"] == strategy
                 and r.data.params.get("dataset.preset", "?") == preset
                 and r.data.params["seed"] == seed and r.data.params["discovery.rounds"] != "1"]
        for r in match:
            h = {m.key: m.value for k in ("test/sr_top5", "test/loc_median_m")
                 for m in clients[r.info.run_id].get_metric_history(r.info.run_id, k)
                 if m.step == 1}
            same = all(np.isclose(h[k], metrics[k]) for k in h)
            print(f"\nrounds=1 run ({preset}, {strategy}, seed {seed}) vs round 1 of the rounds="
                  f"{r.data.params['discovery.rounds']} run: "
                  + ", ".join(f"{k} {metrics[k]:.4f} vs {h[k]:.4f}" for k in h)
                  + (" (equal)" if same else " (DIFFERENT)"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for name in ("run", "summarise"):
        p = sub.add_parser(name)
        if name == "run":
            p.add_argument("--out", required=True, help="paths.outputs of the sweep")
        else:
            p.add_argument("--out", required=True, nargs="+", help="paths.outputs of sweeps")
        p.add_argument("--rounds", type=int, default=3)
        if name == "run":
            p.add_argument("--preset", default="default")
            p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
            p.add_argument("--strategies", nargs="+", default=list(STRATEGIES))
            p.add_argument("--epochs", type=int, default=1)
            p.add_argument("--threads", type=int, default=1)
            p.add_argument("--warm-start", action="store_true")
            p.add_argument("--check-round1", action="store_true")
            p.add_argument("extra", nargs="*", help="more overrides, e.g. strategy.K=60")
        else:
            p.add_argument("--all-rounds", action="store_true")
    args = parser.parse_args()
    run(args) if args.command == "run" else summarise(args)


if __name__ == "__main__":
    main()
