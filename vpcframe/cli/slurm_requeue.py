"""A SLURM job at its time limit (or preempted): stop it like SIGTERM, then let submitit requeue it.

submitit (``hydra/launcher=submitit_slurm``, ``slurm_cpu``, ``slurm_gpu``) submits with
``--signal=USR2@<signal_delay_s>`` and installs a handler that re-pickles the job
(Hydra's launcher is checkpointable: the same job, overrides and folder), runs
``scontrol requeue`` and exits, whatever the job is doing. vpcframe takes that signal over in
the job (:func:`take_over`, called by :func:`vpcframe.cli.signals.install`): it is handled
like SIGTERM (``fit`` stops at the next batch boundary and saves the resume checkpoint, the run
ends KILLED, the folder is marked INTERRUPTED), and only then :func:`requeue_after` hands the
signal to submitit's handler, which requeues (``hydra.launcher.max_num_timeout`` timeouts at
most; a preemption always) and exits. The requeued job (``SLURM_RESTART_COUNT`` > 0) resumes
the fit from that checkpoint as with ``resume=true`` (vpcframe.tracking.job), in a new run
tagged ``vpcframe.resumed_from_run`` and ``slurm.restart_count``; the sweep's parent does not
count the KILLED run its requeued job continued. Why submitit's requeue and not Lightning's
SLURM auto-requeue: docs/SCALE.md, "Time limits and requeue".
"""

from __future__ import annotations

import logging
import os
import signal
from typing import Any, Callable

log = logging.getLogger(__name__)

#: submitit's checkpoint signal of this process and its handler, once taken over.
_SUBMITIT: dict[str, Any] = {}


def _submitit_signal() -> int | None:
    name = os.environ.get("SUBMITIT_PREEMPT_SIGNAL", "USR2").upper().removeprefix("SIG")
    return getattr(signal, f"SIG{name}", None)


def take_over(handler: Callable[[int, Any], None]) -> tuple[int, ...]:
    """If submitit's requeue handler is installed for its signal, remember it and install
    ``handler`` instead; returns the signals taken over (none outside a submitit SLURM job)."""
    signum = _submitit_signal()
    current = signal.getsignal(signum) if signum is not None else None
    if getattr(current, "__name__", "") == "checkpoint_and_try_requeue":
        _SUBMITIT.update(signum=signum, handler=current)
    if _SUBMITIT:
        signal.signal(_SUBMITIT["signum"], handler)
        return (_SUBMITIT["signum"],)
    return ()


def requeue_after(exc: BaseException) -> None:
    """If ``exc`` is the job stopped by submitit's signal (its run already ended), requeue it
    through submitit's handler: that raises ``SystemExit`` (requeued) or submitit's
    ``UncompletedJobError`` (not requeued: too many timeouts). Otherwise a no-op."""
    if not _SUBMITIT or getattr(exc, "signum", None) != _SUBMITIT["signum"]:
        return
    log.warning("SLURM job %s: time limit or preemption signal; the resume checkpoint is saved, "
                "requeueing (the requeued job resumes the fit)", os.environ.get("SLURM_JOB_ID", "?"))
    signal.signal(signal.SIGTERM, signal.SIG_IGN)  # `scontrol requeue` terminates this job: done
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _SUBMITIT["handler"](_SUBMITIT["signum"], None)
