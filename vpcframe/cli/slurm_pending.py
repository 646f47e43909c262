"""A SLURM job PENDING for a reason that cannot clear: cancel the sweep's array and say so.

The preflight (:mod:`vpcframe.cli.slurm_preflight`) catches the requests a partition can never
serve before anything is submitted; the partition can still change afterwards (an admin lowers
``MaxTime``, a feature goes away, every node is drained) and submitit would then wait forever.
:func:`watch_pending` (started by the preflight callback for SLURM launchers) polls ``squeue``
every ``poll_s`` seconds; a job of the sweep whose reason is one of :func:`cannot_clear`'s on
two polls in a row is cancelled with its array (:func:`vpcframe.cli.slurm_cancel.cancel_arrays`:
running tasks end their runs KILLED first) and :class:`SlurmJobStuck` is raised in the main
thread. The app then ends the sweep's parent run **FAILED** (the sweep could not run, nobody
stopped it) and prints one line, exit status 1::

    vpcframe: error: SLURM job 41_[1-2] cannot start: PENDING with Reason=PartitionTimeLimit,
    which does not clear by itself; cancelled job 41 (sweep: 1 of 3 jobs FINISHED (#0 ...);
    2 never started; sweep parent run 3f.. ended FAILED)
"""

from __future__ import annotations

import _thread
import logging
import re
import signal
import subprocess
import threading
from pathlib import Path
from types import FrameType

log = logging.getLogger(__name__)

#: Reasons that a job's own request causes and that nothing but an admin or a new submission
#: changes (squeue's JOB REASON CODES); ``ReqNodeNotAvail`` only when no node of the partition
#: could ever take the job (:func:`cannot_clear`).
NEVER_CLEARS = frozenset({
    "PartitionConfig", "PartitionNodeLimit", "PartitionTimeLimit", "BadConstraints",
    "DependencyNeverSatisfied", "InvalidAccount", "InvalidQOS", "QOSNotAllowed",
    "AccountNotAllowed"})
#: Per-job QOS / association limits the request itself exceeds (``QOSMaxCpuPerJobLimit``...).
PER_JOB_LIMIT = re.compile(r"^(QOS|Assoc)Max\w*PerJob\w*$")
#: Reasons about the availability of nodes (squeue shows the second, a description, for a
#: partition whose nodes are all down or drained): stuck only if no node of the partition is up.
NODE_REASONS = ("ReqNodeNotAvail", "Nodes required for job are DOWN, DRAINED")
#: Node states that only an admin undoes (``sinfo %T``; a trailing ``*``: not responding).
DEAD_NODE_STATES = ("down", "drained", "draining", "drain", "fail", "failing", "future", "inval")
#: The signal number under which the watcher raises in the main thread (no real signal is sent:
#: :func:`_thread.interrupt_main` calls the handler installed for it).
WAKE_MAIN = signal.SIGALRM


class SlurmJobStuck(BaseException):
    """A job of the sweep can never start (the message is the line, without ``vpcframe: error:``).
    A ``BaseException``: it passes Hydra's and submitit's ``except Exception``."""


def cannot_clear(reason: str, node_states: list[str]) -> bool:
    """Whether a PENDING job's ``reason`` (squeue ``%r``) never clears by itself;
    ``node_states`` are those of its partition's nodes (for :data:`NODE_REASONS`)."""
    code = reason.split(",")[0].strip().strip("()")
    if code in NEVER_CLEARS or PER_JOB_LIMIT.match(code):
        return True
    if reason.strip().startswith(NODE_REASONS):
        return bool(node_states) and all(s.rstrip("*~#$@^-+").lower() in DEAD_NODE_STATES
                                         for s in node_states)
    return False


def _squeue(args: list[str]) -> list[list[str]]:
    out = subprocess.run(["squeue", "-h", *args], capture_output=True, text=True, timeout=30)
    return [line.split("|") for line in out.stdout.splitlines() if line] if out.returncode == 0 else []


def stuck_jobs(ids: list[str]) -> dict[str, str]:
    """The PENDING jobs of ``ids`` (array ids) whose reason cannot clear: job -> reason."""
    pending = _squeue(["-t", "PENDING", "-j", ",".join(ids), "-o", "%i|%r|%P"])
    states: dict[str, list[str]] = {}
    stuck = {}
    for job, reason, partition in (row for row in pending if len(row) == 3):
        if reason.startswith(NODE_REASONS) and partition not in states:
            out = subprocess.run(["sinfo", "-h", "-N", "-p", partition, "-o", "%T"],
                                 capture_output=True, text=True, timeout=30)
            states[partition] = out.stdout.split() if out.returncode == 0 else []
        if cannot_clear(reason, states.get(partition, [])):
            stuck[job] = reason
    return stuck


#: The running watchers' stop events (:func:`stop_watching`).
_WATCHING: list[threading.Event] = []


def stop_watching() -> None:
    """Stop the watchers of this process (the sweep has ended)."""
    while _WATCHING:
        _WATCHING.pop().set()


def watch_pending(submitit_dir: Path, poll_s: float = 10.0) -> threading.Event:
    """Start the watcher thread (module docstring); setting the returned event stops it."""
    from vpcframe.cli.slurm_cancel import cancel_arrays, submitted_arrays

    stop = threading.Event()
    _WATCHING.append(stop)
    found: list[str] = []

    def wake(signum: int, frame: FrameType | None) -> None:
        if found:
            raise SlurmJobStuck(found[0])

    def loop() -> None:
        seen: dict[str, str] = {}
        while not stop.wait(poll_s):
            ids = submitted_arrays(submitit_dir)
            try:
                now = stuck_jobs(ids) if ids else {}
            except (OSError, subprocess.SubprocessError) as exc:
                log.warning("could not read the SLURM queue: %s", exc)
                continue
            confirmed = {job: r for job, r in now.items() if seen.get(job) == r}
            seen = now
            if confirmed and not stop.is_set():
                job, reason = next(iter(confirmed.items()))
                log.error("SLURM job %s is PENDING with Reason=%s, which does not clear by itself: "
                          "cancelling job(s) %s", job, reason, ", ".join(ids))
                try:
                    cancel_arrays(ids)
                except (OSError, subprocess.SubprocessError) as exc:  # still stop the submitter
                    log.error("could not cancel the SLURM array: %s", exc)
                found.append(f"SLURM job {job} cannot start: PENDING with Reason={reason}, which "
                             f"does not clear by itself; cancelled job {', '.join(ids)}")
                _thread.interrupt_main(WAKE_MAIN)
                return

    signal.signal(WAKE_MAIN, wake)
    threading.Thread(target=loop, name="vpcframe-slurm-pending", daemon=True).start()
    return stop
