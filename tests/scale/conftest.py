"""Fixtures of the scale tests: the ``vpcframe`` script in a subprocess, MLflow read-back, and the
real services (a one-node SLURM cluster, PostgreSQL + ``mlflow server``), started once per
session and stopped afterwards by PID / process group."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

# Make tests/scale/services.py and scale_helpers.py importable under --import-mode=importlib.
sys.path.insert(0, str(Path(__file__).parent))

import services  # noqa: E402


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
