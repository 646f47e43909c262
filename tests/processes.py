"""Stopping the servers the tests start (each in a process group of its own: ``start_new_session``)."""

from __future__ import annotations

import os
import signal
import subprocess


def stop_process_group(proc: subprocess.Popen, grace_s: float = 30) -> bool:
    """SIGTERM the process group led by ``proc`` (a server and its workers); SIGKILL the group
    if its leader has not exited after ``grace_s`` seconds. True when it exited on SIGTERM."""
    try:
        os.killpg(proc.pid, signal.SIGTERM)
    except ProcessLookupError:  # the whole group is gone already
        proc.wait(timeout=grace_s)
        return True
    try:
        proc.wait(timeout=grace_s)
        return True
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
        return False
