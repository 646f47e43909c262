from __future__ import annotations

import itertools
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

# Make tests/evaluation/evaluation_helpers.py importable as ``evaluation_helpers`` under
# --import-mode=importlib.
sys.path.insert(0, str(Path(__file__).parent))


@dataclass(frozen=True)
class Store:
    """A real MLflow SQLite store with the runs the report tests read."""

    uri: str
    parent_id: str  # sweep parent of exactly two finished children
    child_ids: tuple[str, ...]
    root: Path


def _log_run(client, experiment_id, strategy, k, seed, rng, parent=None, status="FINISHED"):
    from mlflow.entities import Metric, Param

    tags = {"mlflow.parentRunId": parent} if parent else {}
    run = client.create_run(experiment_id, run_name=f"{strategy} K={k} seed={seed}", tags=tags)
    params = {"strategy.name": strategy, "seed": str(seed), "extractor.name": "colorhist",
              "dataset.name": "synthetic"}
    if k is not None:
        params["strategy.K"] = str(k)
    metrics = {
        "partition/n_classes": float(k or 40) - rng.integers(0, 3),
        "test/sr_top5": rng.uniform(0.2, 0.6), "test/nsr_top1": rng.uniform(0.001, 0.02),
        "test/loss": rng.uniform(2, 4), "test/sr_top1": rng.uniform(0.05, 0.2),
        "test/loc_median_m": rng.uniform(5, 80), "test/loc_within_18m": rng.uniform(0.1, 0.6),
        "test/n_valid": 100.0,
    }
    client.log_batch(
        run.info.run_id,
        params=[Param(key, value) for key, value in params.items()],
        metrics=[Metric(key, float(value), 0, 0) for key, value in metrics.items()],
    )
    client.set_terminated(run.info.run_id, status)
    return run.info.run_id


@pytest.fixture(scope="session")
def mlflow_store(tmp_path_factory) -> Store:
    """Experiments: ``vpcframe`` (a FINISHED sweep parent with two children, time and location
    at K=10, plus one standalone location K=20 run, one FAILED and one RUNNING run),
    ``seeds`` (time K=10 seeds 0-2, location K=10 seeds 0-1, location K=20 seed 0, and a
    grid_heading run without K) and ``empty`` (one RUNNING run only)."""
    from mlflow.tracking import MlflowClient

    root = tmp_path_factory.mktemp("mlflow")
    uri = f"sqlite:///{root / 'mlflow.db'}"
    client = MlflowClient(tracking_uri=uri)
    rng = np.random.default_rng(0)

    main = client.create_experiment("vpcframe", artifact_location=str(root / "artifacts"))
    parent = client.create_run(main, run_name="sweep", tags={"vpcframe.sweep_parent": "true"})
    parent_id = parent.info.run_id
    children = tuple(
        _log_run(client, main, strategy, 10, 0, rng, parent=parent_id)
        for strategy in ("location", "time")
    )
    client.set_terminated(parent_id, "FINISHED")
    _log_run(client, main, "location", 20, 1, rng)
    _log_run(client, main, "time", 20, 0, rng, status="FAILED")
    _log_run(client, main, "time", 30, 0, rng, status="RUNNING")

    seeds = client.create_experiment("seeds", artifact_location=str(root / "artifacts-seeds"))
    for strategy, k, seed in itertools.chain(
        (("time", 10, s) for s in range(3)), (("location", 10, s) for s in range(2)),
        [("location", 20, 0), ("grid_heading", None, 0)],
    ):
        _log_run(client, seeds, strategy, k, seed, rng)

    empty = client.create_experiment("empty", artifact_location=str(root / "artifacts-empty"))
    _log_run(client, empty, "time", 10, 0, rng, status="RUNNING")
    return Store(uri=uri, parent_id=parent_id, child_ids=children, root=root)
