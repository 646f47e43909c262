"""One MLflow run per Hydra job: created up front (so DDP ranks and the Lightning logger share
it) and always ended: :class:`JobRun` is a context manager that ends its run FINISHED, FAILED
or KILLED (:func:`run_status`)."""

from __future__ import annotations

import logging
import os
import re
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any, Iterable, Mapping

from mlflow.entities import Metric, Param, RunTag
from mlflow.tracking import MlflowClient

from vpcframe import __version__
from vpcframe.config.resolvers import sqlite_path
from vpcframe.tracking import names, space_reserve
from vpcframe.tracking.reachability import check_tracking_uri
from vpcframe.tracking.redact import redact_uri
from vpcframe.tracking.store import prepare_store

log = logging.getLogger(__name__)

SWEEP_PARENT_ENV = names.SWEEP_PARENT_ENV

#: MLflow's per-request limits for log_batch.
_MAX_PARAMS_PER_BATCH = 100
_MAX_METRICS_PER_BATCH = 1000


#: Folder beside a local SQLite store's database file that holds the artifacts of the
#: experiments vpcframe creates in that store.
ARTIFACTS_DIRNAME = "mlartifacts"


def default_artifact_location(tracking_uri: str, experiment: str) -> str | None:
    """Where a new experiment ``experiment`` in ``tracking_uri`` keeps its artifacts when
    ``tracking.artifact_location`` is not set.

    For a local SQLite store (``sqlite:///<path to .db>``): the ``file://`` URI of
    ``<ARTIFACTS_DIRNAME>/<experiment>`` beside the database file (characters other than
    letters, digits, ``.``, ``_`` and ``-`` in the name become ``_``), so a store and its
    artifacts stay together whatever folder a run starts from (MLflow's own default is
    ``./mlruns`` under the current folder). For an in-memory database and any other store (a
    tracking server, PostgreSQL): ``None``, i.e. the store's or server's own default.
    """
    database = sqlite_path(tracking_uri)
    if database is None:
        return None
    folder = re.sub(r"[^A-Za-z0-9._-]", "_", experiment).strip(".") or "_"
    return (database.parent / ARTIFACTS_DIRNAME / folder).as_uri()


def artifact_location_uri(location: str) -> str:
    """``location`` as an artifact URI: a URI (``s3://...``, ``file://...``) is kept, a
    filesystem path (relative to the current folder) becomes an absolute ``file://`` URI."""
    if "://" in location:
        return location
    return Path(location).expanduser().resolve().as_uri()


def source_git_commit() -> str | None:
    """The git commit of the vpcframe source tree, when it is a git checkout."""
    source_dir = Path(__file__).resolve().parents[2]
    try:
        out = subprocess.run(
            ["git", "-C", str(source_dir), "rev-parse", "HEAD"],
            capture_output=True, text=True, timeout=5, check=True,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None


def run_status(exc: BaseException | None) -> str:
    """The status a run ends with when ``exc`` ends its block (``None``: the block completed).

    ``FINISHED`` without an exception; ``FAILED`` for an ``Exception`` (the code failed);
    ``KILLED`` for any other ``BaseException``: the process is being stopped, not failing --
    :class:`vpcframe.cli.signals.JobInterrupted` (what SIGTERM / SIGINT raise in a job),
    ``KeyboardInterrupt``, and ``SystemExit``, which includes Lightning's ``SIGTERMException``
    and Lightning's ``sys.exit(1)`` after a ``KeyboardInterrupt`` in ``fit``.
    """
    if exc is None:
        return "FINISHED"
    return "FAILED" if isinstance(exc, Exception) else "KILLED"


@dataclass
class JobRun:
    """Handle of a job's MLflow run (status RUNNING until it is ended).

    As a context manager it owns the run's end: leaving the ``with`` block ends the run with
    :func:`run_status` of the exception that leaves it (``FINISHED`` when none does), unless
    the block ended it already (:meth:`end`, e.g. a sweep's parent judged by its children).
    The exception goes on. ``status`` is the status the run was ended with (``None`` while
    it runs).
    """

    client: MlflowClient
    run_id: str
    experiment_id: str
    tracking_uri: str
    status: str | None = None

    def __enter__(self) -> JobRun:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if self.status is None:
            self.end(run_status(exc))

    def log_params(self, params: Mapping[str, str]) -> None:
        items = [Param(k, v) for k, v in params.items()]
        for start in range(0, len(items), _MAX_PARAMS_PER_BATCH):
            self.client.log_batch(self.run_id, params=items[start : start + _MAX_PARAMS_PER_BATCH])

    def log_metrics(self, metrics: Mapping[str, float], step: int = 0) -> None:
        now = int(time.time() * 1000)
        items = [Metric(k, float(v), now, step) for k, v in metrics.items()]
        for start in range(0, len(items), _MAX_METRICS_PER_BATCH):
            self.client.log_batch(self.run_id, metrics=items[start : start + _MAX_METRICS_PER_BATCH])

    def set_tags(self, tags: Mapping[str, str]) -> None:
        self.client.log_batch(self.run_id, tags=[RunTag(k, str(v)) for k, v in tags.items()])

    def log_artifact(self, path: Path, artifact_path: str | None = None) -> None:
        self.client.log_artifact(self.run_id, str(path), artifact_path)

    def log_text(self, text: str, artifact_file: str) -> None:
        self.client.log_text(self.run_id, text, artifact_file)

    def log_artifacts(self, paths: Iterable[Path], artifact_path: str | None = None) -> None:
        for path in paths:
            self.log_artifact(path, artifact_path)

    def end(self, status: str) -> None:
        """Terminate the run with ``FINISHED``, ``FAILED`` or ``KILLED`` (sets its end time)."""
        try:
            self.client.set_terminated(self.run_id, status)
        except Exception as exc:  # reliab-b #27.5: on a full disk, free the reserve, retry once
            if not space_reserve.release_on_disk_full(exc):
                raise
            self.client.set_terminated(self.run_id, status)
        space_reserve.release()
        self.status = status


def start_job_run(
    tracking_uri: str,
    experiment: str,
    run_name: str,
    tags: Mapping[str, Any] | None = None,
    parent_run_id: str | None = None,
    artifact_location: str | None = None,
) -> JobRun:
    """Create the job's run (status RUNNING) and tag it with version, commit and parent.

    ``artifact_location`` is ``tracking.artifact_location`` (a path or URI; ``None``:
    :func:`default_artifact_location`), used when the experiment has to be created.
    Raises :class:`~vpcframe.tracking.reachability.TrackingUnreachableError` within seconds
    when the store cannot be reached (before MLflow's own minutes of retries).
    """
    check_tracking_uri(tracking_uri)
    location = (artifact_location_uri(artifact_location) if artifact_location
                else default_artifact_location(tracking_uri, experiment))
    experiment_id = prepare_store(tracking_uri, experiment, location)  # under a file lock
    space_reserve.hold(sqlite_path(tracking_uri))  # room to end the run on a full disk
    client = MlflowClient(tracking_uri=tracking_uri)
    all_tags = {names.VERSION_TAG: __version__, names.SOURCE_NAME_TAG: "vpcframe"}
    commit = source_git_commit()
    if commit:
        all_tags[names.GIT_COMMIT_TAG] = commit
    if parent_run_id:
        all_tags[names.PARENT_RUN_TAG] = parent_run_id
    all_tags.update({k: str(v) for k, v in (tags or {}).items()})
    run = client.create_run(experiment_id, run_name=run_name, tags=all_tags)
    log.info("MLflow run %s (%s) in experiment %r at %s", run.info.run_id, run_name, experiment,
             redact_uri(tracking_uri))
    return JobRun(client, run.info.run_id, experiment_id, tracking_uri)


def parent_run_id_from_env() -> str | None:
    """The sweep's parent run id, when this job runs inside a vpcframe multirun."""
    return os.environ.get(SWEEP_PARENT_ENV) or None
