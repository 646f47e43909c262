"""Fixtures of the scale tests: the ``vpcframe`` script in a subprocess, MLflow read-back, and the
real services (a one-node SLURM cluster, PostgreSQL + ``mlflow server``), started once per
session and stopped afterwards by PID / process group."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

# Make tests/scale/services.py importable as ``services`` under --import-mode=importlib.
sys.path.insert(0, str(Path(__file__).parent))

import services  # noqa: E402

VPCFRAME = str(Path(sys.executable).with_name("vpcframe"))
if not Path(VPCFRAME).exists():
    VPCFRAME = shutil.which("vpcframe") or VPCFRAME

#: The cheap job of these tests: tiny world, the colour-histogram extractor, one epoch.
TINY = ["dataset=synthetic", "dataset.preset=tiny", "extractor=colorhist", "trainer.max_epochs=1",
        "plots.enabled=false", "trainer.enable_progress_bar=false", "strategy.K=5"]


def run_vpcframe(args: list[str], outputs: Path, cache: Path, env: dict[str, str] | None = None,
                 tracking_uri: str | None = None, timeout: float = 1500) -> subprocess.CompletedProcess:
    """Run the ``vpcframe`` script from ``outputs.parent`` with outputs and cache set; the
    tracking URI is ``tracking_uri`` (as ``$MLFLOW_TRACKING_URI``) or the default SQLite store
    ``<outputs>/mlflow.db``."""
    env = {k: v for k, v in (env or os.environ).items() if k != "MLFLOW_TRACKING_URI"}
    if tracking_uri:
        env["MLFLOW_TRACKING_URI"] = tracking_uri
    outputs.parent.mkdir(parents=True, exist_ok=True)
    cmd = [VPCFRAME, *args, f"paths.outputs={outputs}", f"paths.cache={cache}"]
    return subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=timeout,
                          cwd=outputs.parent)


def check(proc: subprocess.CompletedProcess) -> subprocess.CompletedProcess:
    assert proc.returncode == 0, proc.stdout[-4000:] + "\n--- stderr ---\n" + proc.stderr[-6000:]
    return proc


@pytest.fixture(scope="session")
def slurm_cluster(tmp_path_factory):
    """A one-node SLURM cluster (munged, slurmctld, slurmd) for this session."""
    try:
        cluster = services.start_slurm(tmp_path_factory.mktemp("slurm"))
    except services.ServiceUnavailable as exc:
        pytest.skip(str(exc))
    yield cluster
    cluster.stop()


@pytest.fixture(scope="session")
def mlflow_server():
    """``mlflow server`` on 127.0.0.1 with a PostgreSQL backend store, for this session."""
    try:
        server = services.start_mlflow_server()
    except services.ServiceUnavailable as exc:
        pytest.skip(str(exc))
    yield server
    server.stop()
