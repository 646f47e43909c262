"""One finished tiny-world run (console script, real MLflow store) shared by the serving tests,
and its test session's images loaded back through the dataset plugin."""

from __future__ import annotations

import os
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from mlflow.tracking import MlflowClient

from vpcframe.testing import console_script

REGISTERED = "vpc-tiny"


@dataclass
class TinyRun:
    uri: str
    run_id: str
    job_dir: Path
    metrics: dict[str, float]
    test_images: np.ndarray
    test_logits: np.ndarray
    stderr: str  # the job's


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory, shared_cache) -> TinyRun:
    outputs = tmp_path_factory.mktemp("serving") / "outputs"
    env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}
    cmd = [console_script("vpcframe"), "dataset=synthetic", "dataset.preset=tiny",
           "extractor=colorhist", "trainer.max_epochs=1", f"tracking.register_model={REGISTERED}",
           f"paths.outputs={outputs}", f"paths.cache={shared_cache}"]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600,
                          cwd=outputs.parent)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-5000:]
    uri = f"sqlite:///{outputs}/mlflow.db"
    client = MlflowClient(uri)
    (run,) = client.search_runs([client.get_experiment_by_name("vpcframe").experiment_id])
    job_dir = Path(run.data.tags["vpcframe.output_dir"])
    from vpcframe.plugins.registry import get_registry

    dataset = get_registry().create("dataset", {"name": "synthetic", "preset": "tiny"})
    test = dataset.load(image_size=64, cache_dir=shared_cache).test
    return TinyRun(uri, run.info.run_id, job_dir, run.data.metrics, np.asarray(test.images),
                   np.load(job_dir / "test_logits.npy"), proc.stderr)
