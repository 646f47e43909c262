"""When the tracking server dies mid-run: stop waiting, keep what is left to log on disk.

:func:`guard` wraps the MLflow client of a job whose ``tracking.uri`` is a server
(``http(s)://``). The first call that fails because the server cannot be reached (after the
bounded wait of :mod:`vpcframe.tracking.server_wait`) is written to the job's journal and raises
:class:`ServerLost`, a one-line error naming the folder and ``vpcframe-sync``. From then on
every write of the run (metrics, params, tags, artifacts, ``error.txt``, the run's end
``FAILED`` / ``KILLED``) goes to the journal at once, without touching the network, so the job
ends in seconds with one line. ``vpcframe-sync <job folder>`` (:mod:`vpcframe.cli.sync_cmd`)
replays the journal once the server is back: the records, then the run's end.

Journal layout: ``<job folder>/unsynced/journal.jsonl`` (a header line, then one JSON object a
call: ``{"op": "log_batch" | "log_artifact" | "log_text" | "set_terminated", ...}``) and
``unsynced/files/`` (copies of the artifacts).
"""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path
from typing import Any

from vpcframe.tracking.reachability import TrackingUnreachableError
from vpcframe.tracking.redact import redact_uri

JOURNAL_DIR = "unsynced"
JOURNAL_FILE = "journal.jsonl"
#: The calls kept in the journal (any other call while the server is lost raises ServerLost).
_JOURNALED = ("log_batch", "log_metric", "log_param", "set_tag", "log_artifact", "log_text",
              "set_terminated")
_NETWORK_WORDS = ("max retries exceeded", "connection refused", "connectionerror",
                  "failed to establish a new connection", "read timed out",
                  "remotedisconnected", "connection aborted", "connection reset")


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
                 "log_metric": ("run_id", "key", "value", "timestamp", "step"),
                 "log_param": ("run_id", "key", "value"), "set_tag": ("run_id", "key", "value"),
                 "log_artifact": ("run_id", "local_path", "artifact_path"),
                 "log_text": ("run_id", "text", "artifact_file"),
                 "set_terminated": ("run_id", "status", "end_time")}[op]
        record = {"op": op, **dict(zip(names, args)), **kwargs}
        if op == "set_terminated" and record.get("end_time") is None:
            record["end_time"] = int(time.time() * 1000)
        if op in ("log_batch", "log_metric") and record.get("timestamp", 0) is None:
            record["timestamp"] = int(time.time() * 1000)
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
           "connection_lost", "guard"]
