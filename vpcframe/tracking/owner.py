"""Which process owns a RUNNING run, and ending the runs whose owner is gone.

A process killed with SIGKILL (or by the OOM killer) cannot end its run. Each job's run, and
each sweep's parent run (owned by the sweep's process: :mod:`vpcframe.tracking.sweep`), is
tagged with its owner (:func:`owner_tags`: host, pid, and the process's start time, which
tells a reused pid apart); :func:`end_stale_runs` (each job once its run exists, and
``vpcframe-runs cleanup``) ends ``FAILED``, tagged :data:`STALE_TAG`, the RUNNING runs owned by
this host whose pid is dead or reused. Other hosts' runs, and untagged ones, are left alone.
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
    """End the store's runs whose owner is gone (one warning line each); returns their ids."""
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
