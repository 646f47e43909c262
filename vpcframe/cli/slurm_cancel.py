"""SIGTERM / SIGINT to the process that submitted a SLURM sweep: cancel its array, then stop.

submitit's launcher waits for the array in the submitting process; killed there, it used to
leave the array queued and the sweep's parent run RUNNING. :func:`cancel_on_signal` (installed
by :class:`~vpcframe.cli.slurm_preflight.SweepPreflightCallback` for SLURM launchers) makes the first
signal

1. cancel the array's pending tasks (they never start), send SIGINT to its running tasks
   (``scancel --signal=INT``: vpcframe's job handler ends each started child run KILLED;
   submitit itself ignores SIGTERM), wait until they are gone or ``grace_s`` passed, then
   ``scancel`` the whole array;
2. raise :class:`~vpcframe.cli.signals.JobInterrupted`, so that the app ends the parent run
   KILLED and prints one line naming what the jobs did (``vpcframe.tracking.sweep``).

The array's ids are read from submitit's folder (``<sweep dir>/.submitit/<array id>_<task>``).
"""

from __future__ import annotations

import logging
import signal
import subprocess
import time
from pathlib import Path
from types import FrameType

from vpcframe.cli import signals

log = logging.getLogger(__name__)


def submitted_arrays(submitit_dir: Path) -> list[str]:
    """The SLURM job ids (array ids) under submitit's folder, oldest first."""
    if not submitit_dir.is_dir():
        return []
    ids = {p.name.split("_")[0] for p in submitit_dir.iterdir() if p.is_dir()}
    return sorted((i for i in ids if i.isdigit()), key=int)


def _running(ids: list[str]) -> list[str]:
    """The running (or completing) tasks of the arrays ``ids`` (``41_0``...)."""
    out = subprocess.run(["squeue", "-h", "-r", "-t", "RUNNING,COMPLETING", "-j", ",".join(ids),
                          "-o", "%i"], capture_output=True, text=True, timeout=30)
    return out.stdout.split() if out.returncode == 0 else []


def cancel_arrays(ids: list[str], grace_s: float = 45.0) -> None:
    """Cancel the pending tasks of ``ids`` (so that none starts when a running one ends), send
    SIGINT to the running ones, wait for them (at most ``grace_s``), cancel all (``scancel
    --signal`` goes to running tasks only: on a pending one it hangs)."""
    if not ids:
        return
    subprocess.run(["scancel", "--state=PENDING", *ids], capture_output=True, timeout=30)
    running = _running(ids)
    if running:
        subprocess.run(["scancel", "--signal=INT", *running], capture_output=True, timeout=30)
    deadline = time.monotonic() + grace_s
    while running and time.monotonic() < deadline and _running(ids):
        time.sleep(1.0)
    subprocess.run(["scancel", *ids], capture_output=True, timeout=30)
    log.warning("cancelled SLURM job(s) %s", ", ".join(ids))


def cancel_on_signal(submitit_dir: Path) -> None:
    """Install the handlers described in the module docstring (main thread only)."""
    if not signals.install():
        return
    chained = {signum: signal.getsignal(signum) for signum in signals.HANDLED}

    def handler(signum: int, frame: FrameType | None) -> None:
        for sig in signals.HANDLED:  # a second signal while cancelling: vpcframe's "now"
            signal.signal(sig, chained[sig])
        try:
            cancel_arrays(submitted_arrays(submitit_dir))
        except (OSError, subprocess.SubprocessError) as exc:
            log.error("could not cancel the SLURM array: %s", exc)
        chained[signum](signum, frame)  # raises JobInterrupted

    for signum in signals.HANDLED:
        signal.signal(signum, handler)
