"""Which process owns a RUNNING run, and ending the runs whose owner is gone.

A process killed with SIGKILL (or by the OOM killer) cannot end its MLflow run: it would stay
``RUNNING`` forever. Each job's run is therefore tagged with its owner (:func:`owner_tags`:
host name, pid, and the process's start time, which tells a reused pid apart). Every job, once
its own run exists, and ``vpcframe-runs cleanup`` call :func:`end_stale_runs`: a RUNNING run
owned by this host whose pid is dead, or alive but started at another time, is ended
``FAILED`` with the tag :data:`STALE_TAG` saying why. Runs of other hosts are never touched
(their processes cannot be checked from here); runs without owner tags neither.
"""

from __future__ import annotations

import logging
import os
import socket
from pathlib import Path

log = logging.getLogger(__name__)

HOST_TAG = "vpcframe.owner.host"
PID_TAG = "vpcframe.owner.pid"
#: ``<boot id>:<start time in clock ticks since boot>`` (Linux), ``""`` elsewhere.
START_TAG = "vpcframe.owner.start"
#: On a run ended by :func:`end_stale_runs`: why its owner is considered gone.
STALE_TAG = "vpcframe.ended_stale"


def process_start(pid: int) -> str:
    """A string that differs between two processes that had the same ``pid`` (``""`` when
    unknown: no ``/proc``, or no such process)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
        boot = Path("/proc/sys/kernel/random/boot_id").read_text().strip()
    except OSError:
        return ""
    fields = stat.rsplit(")", 1)[1].split()  # after "(command name)", which may hold spaces
    return f"{boot}:{fields[19]}"  # field 22 of proc(5): starttime


def owner_tags() -> dict[str, str]:
    pid = os.getpid()
    return {HOST_TAG: socket.gethostname(), PID_TAG: str(pid), START_TAG: process_start(pid)}


def gone_reason(tags: dict[str, str]) -> str | None:
    """Why the owner recorded in a run's ``tags`` is gone (``None``: alive, or not checkable)."""
    if tags.get(HOST_TAG) != socket.gethostname() or not tags.get(PID_TAG, "").isdigit():
        return None
    pid = int(tags[PID_TAG])
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return f"owner process {pid} on {tags[HOST_TAG]} is gone"
    except PermissionError:
        pass  # alive, another user's
    recorded, now = tags.get(START_TAG, ""), process_start(pid)
    if recorded and now and recorded != now:
        return f"owner process {pid} on {tags[HOST_TAG]} is gone (pid reused by another process)"
    return None


def end_stale_runs(tracking_uri: str) -> list[str]:
    """End ``FAILED`` every RUNNING run of the store whose owner on this host is gone; returns
    their ids. Each is reported in one warning line."""
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri)
    ids = [e.experiment_id for e in client.search_experiments()]
    if not ids:
        return []
    query = f"attributes.status = 'RUNNING' and tags.`{HOST_TAG}` = '{socket.gethostname()}'"
    ended = []
    for run in client.search_runs(ids, filter_string=query, max_results=5000):
        reason = gone_reason(run.data.tags)
        if reason is None:
            continue
        client.set_tag(run.info.run_id, STALE_TAG, reason)
        client.set_terminated(run.info.run_id, "FAILED")
        log.warning("ended stale MLflow run %s (%s) FAILED: %s", run.info.run_id,
                    run.info.run_name, reason)
        ended.append(run.info.run_id)
    return ended


__all__ = ["HOST_TAG", "PID_TAG", "STALE_TAG", "START_TAG", "end_stale_runs", "gone_reason",
           "owner_tags", "process_start"]
