"""Preparing an MLflow store once, before parallel jobs write to it.

A fresh SQLite store is created by the first client that opens it (MLflow runs its schema
migrations then), and an experiment by the first run that names it. When two launcher
processes (joblib workers, submitit or SLURM jobs) do either at the same moment, one of them
fails ("database is locked", "table already exists", a unique-constraint error on the
experiment name). :func:`prepare_store` does both under an inter-process file lock: the sweep
callback calls it before any job starts, and every job's run start calls it again (then it only
reads the experiment back, a few milliseconds under the lock).

The lock file of a ``sqlite:///<path>`` store is ``<path>.lock`` beside the database (so it works
across processes and, on a shared file system, across the nodes of a cluster). For any other
store (a tracking server, PostgreSQL) the server serialises writes; the lock is then a file in
the temporary folder keyed by the URI, which only orders the processes of one machine, and an
experiment created meanwhile by another machine is read back instead of failing.
"""

from __future__ import annotations

import hashlib
import logging
import tempfile
from pathlib import Path

from filelock import FileLock
from mlflow.exceptions import MlflowException
from mlflow.tracking import MlflowClient
from sqlalchemy.exc import SQLAlchemyError

from vpcframe.config.resolvers import sqlite_path
from vpcframe.tracking import names
from vpcframe.tracking.sqlite_store import create_sqlite_store, repair_sqlite_store

log = logging.getLogger(__name__)

#: Seconds a process waits for another one preparing the same store.
LOCK_TIMEOUT_S = 600.0


def ensure_experiment(client: MlflowClient, name: str,
                      artifact_location: str | None = None) -> str:
    """The id of experiment ``name``, created if missing, tagged to open on the runs table.

    ``artifact_location`` (a URI, see :func:`artifact_location_uri`) is where a newly created
    experiment stores artifacts (``None``: MLflow's default). MLflow fixes it per experiment
    at creation: an existing experiment keeps its own, which is logged when it differs.
    """
    experiment = client.get_experiment_by_name(name)
    if experiment is None:
        experiment_id = client.create_experiment(name, artifact_location=artifact_location)
    else:
        experiment_id = experiment.experiment_id
        if experiment.lifecycle_stage == "deleted":
            raise RuntimeError(
                f"MLflow experiment {name!r} is deleted; restore it or choose another "
                f"tracking.experiment"
            )
        existing = experiment.artifact_location
        if artifact_location and existing.rstrip("/") != artifact_location.rstrip("/"):
            log.info("MLflow experiment %r keeps its artifacts at %s (fixed when it was "
                     "created; %s applies to new experiments)", name, existing,
                     artifact_location)
    client.set_experiment_tag(experiment_id, names.EXPERIMENT_KIND_TAG, names.EXPERIMENT_KIND)
    return experiment_id


def lock_path(tracking_uri: str) -> Path:
    """The lock file that serialises the preparation of ``tracking_uri``."""
    database = sqlite_path(tracking_uri)
    if database is not None:
        return database.with_name(database.name + ".lock")
    digest = hashlib.sha256(tracking_uri.encode()).hexdigest()[:16]
    return Path(tempfile.gettempdir()) / f"vpcframe-mlflow-{digest}.lock"


def _experiment_id(tracking_uri: str, experiment: str, artifact_location: str | None) -> str:
    client = MlflowClient(tracking_uri=tracking_uri)
    try:
        return ensure_experiment(client, experiment, artifact_location)
    except MlflowException:
        # Created by a process this lock does not order (another machine): read it back.
        found = client.get_experiment_by_name(experiment)
        if found is None:
            raise
        return found.experiment_id


def prepare_store(tracking_uri: str, experiment: str, artifact_location: str | None = None) -> str:
    """Open (create, migrate) the store of ``tracking_uri`` and make sure ``experiment`` exists,
    under the store's file lock; return the experiment id.

    ``artifact_location`` is the artifact URI a newly created experiment gets (see
    :func:`ensure_experiment`).
    """
    database = sqlite_path(tracking_uri)
    if database is not None:
        database.parent.mkdir(parents=True, exist_ok=True)
    lock = lock_path(tracking_uri)
    with FileLock(str(lock), timeout=LOCK_TIMEOUT_S):
        # reliab-b #27.5: a SQLite store is created whole (temporary file, then rename), and
        # one left half-created by an older version is repaired (vpcframe.tracking.sqlite_store).
        if database is not None and not database.exists():
            create_sqlite_store(database)
        try:
            experiment_id = _experiment_id(tracking_uri, experiment, artifact_location)
        except (MlflowException, SQLAlchemyError) as exc:  # MLflow lets migration errors out
            if database is None or not database.is_file():
                raise
            repair_sqlite_store(database, tracking_uri, exc)
            experiment_id = _experiment_id(tracking_uri, experiment, artifact_location)
    log.debug("MLflow store %s prepared (experiment %r = %s)", tracking_uri, experiment,
              experiment_id)
    return experiment_id
