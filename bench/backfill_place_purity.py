"""Log ``partition/place_purity`` (and its two companions) into finished one-round runs that
were recorded before vpcframe logged it, from each run's own ``partition.csv`` artifact and
``gt.*`` params — the values the run would have logged (``tests/discovery/
test_discovery_e2e.py`` checks that the logged value equals the one recomputed this way).
Each run so completed is tagged ``vpcframe.backfilled`` with the metric names.

Multi-round runs are left alone (their per-round history would need every round's
descriptors for ``discovery/feature_place_purity``).

    PYTHONPATH=$PWD .venv/bin/python bench/backfill_place_purity.py \\
        --tracking-uri sqlite:///outputs/mlflow.db --experiment leaderboard
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd
from mlflow.tracking import MlflowClient

from vpcframe.discovery.diagnostics import place_purity
from vpcframe.tracking import names
from vpcframe.types import Poses

TAG = "vpcframe.backfilled"


def backfill(client: MlflowClient, experiment: str) -> int:
    """Complete every finished one-round run of ``experiment`` lacking the metric; return
    how many were completed."""
    found = client.get_experiment_by_name(experiment)
    if found is None:
        raise SystemExit(f"no MLflow experiment named {experiment!r}")
    done = 0
    for run in client.search_runs([found.experiment_id], "attributes.status = 'FINISHED'",
                                  max_results=5000):
        params, metrics = run.data.params, run.data.metrics
        if run.data.tags.get(names.SWEEP_PARENT_TAG) == "true" or "partition/place_purity" in metrics:
            continue
        if int(params.get("discovery.rounds", "1")) != 1 or "gt.max_distance_m" not in params:
            continue
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(client.download_artifacts(run.info.run_id, names.PARTITION_ARTIFACT, tmp))
            table = pd.read_csv(path)
        poses = Poses(table["utime"].to_numpy(np.int64), table[["x", "y"]].to_numpy(float),
                      table["yaw"].to_numpy(float))
        values = place_purity(poses, table["label"].to_numpy(), float(params["gt.max_distance_m"]),
                              float(params["gt.max_heading_deg"]))
        logged = {f"{names.PARTITION_PREFIX}{k}": v for k, v in values.items()}
        for key, value in logged.items():
            client.log_metric(run.info.run_id, key, value, step=0)
        client.set_tag(run.info.run_id, TAG, ",".join(sorted(logged)))
        print(f"{run.info.run_name}: place purity {values['place_purity']:.3f}", flush=True)
        done += 1
    return done


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--tracking-uri", required=True)
    parser.add_argument("--experiment", default="leaderboard")
    args = parser.parse_args()
    print(f"{backfill(MlflowClient(args.tracking_uri), args.experiment)} runs completed")


if __name__ == "__main__":
    main()
