"""A tracking server that dies mid-run: a bounded wait, then the job's remaining records
kept on disk for ``vpcframe-sync`` (docs/RELIABILITY.md, "A tracking server that dies mid-run").

:func:`apply_server_timeout` bounds MLflow's HTTP retries to about ``tracking.server_timeout_s``
(``MLFLOW_HTTP_REQUEST_MAX_RETRIES=3``, ``_BACKOFF_FACTOR=T//12`` (>= 1, sleeps of 2f + 4f),
``_BACKOFF_JITTER=0``, ``_TIMEOUT=T/8`` (>= 2 s) per attempt). :func:`guard` wraps a job's
client for an ``http(s)://`` store: the first call that fails to reach the server is written to
``<job folder>/unsynced/journal.jsonl`` (artifacts copied to ``unsynced/files/``) and raises
:class:`ServerLost` (one line); every later write of the run, its end included, goes to the
journal at once, without network. :mod:`vpcframe.cli.sync_cmd` replays the journal.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import time
from pathlib import Path
from typing import Any

from vpcframe.tracking.reachability import TrackingUnreachableError
from vpcframe.tracking.redact import redact_uri
from vpcframe.validation import check_real

JOURNAL_DIR = "unsynced"
JOURNAL_FILE = "journal.jsonl"
#: The calls kept in the journal (any other call while the server is lost raises ServerLost).
_JOURNALED = ("log_batch", "log_artifact", "log_text", "set_terminated")
_NETWORK_WORDS = ("max retries exceeded", "connection refused", "connectionerror",
                  "failed to establish a new connection", "read timed out",
                  "remotedisconnected", "connection aborted", "connection reset")


def apply_server_timeout(timeout_s: float | None) -> None:
    """Bound MLflow's waits on a server to about ``timeout_s`` (``None``: MLflow's own);
    ValueError naming ``tracking.server_timeout_s`` unless a number >= 1."""
    if timeout_s is None:
        return
    timeout_s = check_real("tracking.server_timeout_s", timeout_s, 1.0)
    os.environ.update({
        "MLFLOW_HTTP_REQUEST_MAX_RETRIES": "3", "MLFLOW_HTTP_REQUEST_BACKOFF_JITTER": "0",
        "MLFLOW_HTTP_REQUEST_BACKOFF_FACTOR": str(max(1, int(timeout_s // 12))),
        "MLFLOW_HTTP_REQUEST_TIMEOUT": str(max(2, round(timeout_s / 8)))})
    logging.getLogger("urllib3.connectionpool").setLevel(logging.ERROR)  # no "Retrying" lines


class ServerLost(TrackingUnreachableError):
    """The tracking server stopped answering mid-run (the message says what to do)."""


def connection_lost(exc: BaseException | None) -> bool:
    """Whether ``exc`` (or an exception it comes from) says the server cannot be reached."""
    import requests

    for _ in range(8):
        if exc is None:
            return False
        if isinstance(exc, (requests.exceptions.ConnectionError, requests.exceptions.Timeout)):
            return True
        if any(word in str(exc).lower() for word in _NETWORK_WORDS):
            return True
        exc = exc.__cause__ or exc.__context__
    return False


def _jsonable(value: Any) -> Any:
    """MLflow entities (Metric, Param, RunTag) as plain lists; the rest as is."""
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if hasattr(value, "key") and hasattr(value, "value"):
        fields = ("key", "value", "timestamp", "step")
        return {f: getattr(value, f) for f in fields if hasattr(value, f)}
    return value


class Journal:
    """The job folder's record of what could not reach the server (see the module docstring)."""

    def __init__(self, job_dir: Path, tracking_uri: str) -> None:
        self.folder = Path(job_dir) / JOURNAL_DIR
        self.tracking_uri = tracking_uri
        self.lost: str | None = None  # why, once the server is lost

    def lose(self, exc: BaseException) -> None:
        text = str(exc).lower()
        self.lost = next((w for w in _NETWORK_WORDS if w in text), type(exc).__name__)
        (self.folder / "files").mkdir(parents=True, exist_ok=True)
        self._append({"tracking_uri": redact_uri(self.tracking_uri), "lost_at": time.time()})

    def _append(self, record: dict[str, Any]) -> None:
        with open(self.folder / JOURNAL_FILE, "a") as f:
            f.write(json.dumps(record) + "\n")
            f.flush()
            os.fsync(f.fileno())

    def record(self, op: str, args: tuple, kwargs: dict[str, Any]) -> None:
        """Append one call (artifacts are copied into ``files/``)."""
        names = {"log_batch": ("run_id", "metrics", "params", "tags"),
                 "log_artifact": ("run_id", "local_path", "artifact_path"),
                 "log_text": ("run_id", "text", "artifact_file"),
                 "set_terminated": ("run_id", "status", "end_time")}[op]
        record = {"op": op, **dict(zip(names, args)), **kwargs}
        if op == "set_terminated" and record.get("end_time") is None:
            record["end_time"] = int(time.time() * 1000)
        if op == "log_artifact":
            source = Path(record["local_path"])
            copy = self.folder / "files" / f"{time.time_ns()}-{source.name}"
            shutil.copy2(source, copy)
            record["local_path"] = str(copy.relative_to(self.folder))
        self._append({k: _jsonable(v) for k, v in record.items()})

    def error(self) -> ServerLost:
        job_dir = self.folder.parent
        return ServerLost(
            f"tracking.uri={redact_uri(self.tracking_uri)} stopped answering mid-run "
            f"({self.lost}); the run's remaining records and its end are kept in "
            f"{self.folder}: run `vpcframe-sync {job_dir}` once the server is back")


class GuardedClient:
    """An ``MlflowClient`` whose calls go to the journal once the server is lost."""

    def __init__(self, client: Any, journal: Journal) -> None:
        self._client, self._journal = client, journal

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_"):
            raise AttributeError(name)
        attr = getattr(self._client, name)
        if not callable(attr):
            return attr

        def call(*args: Any, **kwargs: Any) -> Any:
            journal = self._journal
            if journal.lost is not None:
                if name not in _JOURNALED:
                    raise journal.error()
                return journal.record(name, args, kwargs)
            try:
                return attr(*args, **kwargs)
            except Exception as exc:
                if not connection_lost(exc):
                    raise
                journal.lose(exc)
                if name in _JOURNALED:
                    journal.record(name, args, kwargs)
                raise journal.error() from exc

        return call


def guard(run: Any, job_dir: Path) -> None:
    """Give ``run`` (a :class:`~vpcframe.tracking.mlflow_run.JobRun`) a guarded client when
    its store is a tracking server (other stores are local: nothing to guard)."""
    if str(run.tracking_uri).split("://", 1)[0].lower() in ("http", "https"):
        run.client = GuardedClient(run.client, Journal(job_dir, run.tracking_uri))


__all__ = ["GuardedClient", "JOURNAL_DIR", "JOURNAL_FILE", "Journal", "ServerLost",
           "apply_server_timeout", "connection_lost", "guard"]
