"""SIGTERM / SIGINT during a job: turn the signal into an exception that unwinds the job, so
its MLflow run is ended ``KILLED``, its folder is marked, and the process exits ``128 + signum``
(143 for SIGTERM, 130 for SIGINT, 129 for SIGHUP) with one line on stderr.

Contract:

- :func:`install` (main thread only; a no-op elsewhere) replaces the SIGTERM, SIGINT and
  SIGHUP handlers. The first signal raises :class:`JobInterrupted` in the main thread, wherever it
  is (data loading, world generation, extraction, Lightning's ``fit``, evaluation, plots).
  Lightning's own SIGTERM handler, installed during ``fit``, keeps ours in its chain, so the
  exception also leaves ``fit`` (Lightning would otherwise raise its ``SIGTERMException``, a
  bare ``SystemExit`` whose exit status is 0).
- A second signal while the job is already unwinding exits at once with the same status,
  after a last-chance write bounded by :data:`LAST_CHANCE_S` (:func:`on_exit_at_once`: the
  run ended ``KILLED``, the folder marked); a run that write could not end is ended by the
  next command on its store (:mod:`vpcframe.tracking.owner`).
- :func:`deferred` holds signals back for a short critical section (creating the MLflow run)
  and raises on leaving it if one arrived.
- :func:`stop_softly` (used while Lightning fits, see
  :mod:`vpcframe.training.checkpoints`): the first signal only asks the fit to stop at the
  next batch boundary, so that a consistent checkpoint can be saved; Lightning then raises
  its ``SIGTERMException``, which the app turns into :class:`JobInterrupted` for the signal
  received (:func:`received`).
- In a submitit SLURM job, submitit's time-limit signal (USR2) is handled like SIGTERM; the
  job is requeued once its run has ended (:mod:`vpcframe.cli.slurm_requeue`).
- :class:`JobInterrupted` derives from ``BaseException`` so that ``except Exception`` (Hydra's
  job runner, plugin code) lets it through, like ``KeyboardInterrupt``.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import sys
import threading
import time
from types import FrameType
from typing import Callable, Iterator

#: The signals a job turns into :class:`JobInterrupted` (SIGHUP: the terminal or ssh session
#: closed).
HANDLED = (signal.SIGTERM, signal.SIGINT, signal.SIGHUP)

#: Seconds the immediate exit (a second signal) waits for its last-chance write.
LAST_CHANCE_S = 3.0
#: What a sweep's process sends its joblib workers to stop them, and how long it waits.
STOP_WORKER = signal.SIGUSR1
#: A worker's process name while it runs vpcframe jobs, and once a signal ended its job.
WORKER_NAME, WORKER_DONE = "vpcframe-job", "vpcframe-done"
WORKERS_WAIT_S = 120.0
#: Environment variable holding the pid of the ``vpcframe`` command's own process.
MAIN_PID_ENV = "VPCFRAME_MAIN_PID"


class JobInterrupted(BaseException):
    """The job received ``signum``; :attr:`exit_code` is ``128 + signum``. Picklable (a
    launcher's worker process sends it back to the sweep's process)."""

    def __init__(self, signum: int) -> None:
        self.signum = int(signum)
        super().__init__(f"interrupted by {self.signal_name}")

    def __reduce__(self):
        return (type(self), (self.signum,))

    @property
    def signal_name(self) -> str:
        return signal.Signals(self.signum).name

    @property
    def exit_code(self) -> int:
        return 128 + self.signum


class _State:
    installed = False
    raised: int | None = None  # the signal already turned into JobInterrupted
    defer_depth = 0
    pending: int | None = None
    soft_stop: Callable[[], None] | None = None
    last_chance: Callable[[int], None] | None = None
    sweep_parent = False
    stopped_worker = False  # kept across jobs: a stopped worker starts no other job
    in_worker = False


def _stop_workers(signum: int) -> None:
    """Send :data:`STOP_WORKER` to the processes below this one that run vpcframe jobs (named
    :data:`WORKER_NAME`) and wait, up to :data:`WORKERS_WAIT_S`, until each has unwound its job
    (renamed :data:`WORKER_DONE`) or exited. They do not exit themselves: joblib's pool would
    kill the other workers at once; it ends them, idle, when the sweep's process raises."""
    workers = [pid for pid in _descendants(os.getpid()) if _proc(pid, "comm").startswith(WORKER_NAME)]
    if workers:
        logging.getLogger("vpcframe").warning("%s received: stopping %d worker process(es)",
                                              signal.Signals(signum).name, len(workers))
    for pid in workers:
        with contextlib.suppress(OSError):
            os.kill(pid, STOP_WORKER)
    deadline = time.monotonic() + WORKERS_WAIT_S
    while time.monotonic() < deadline and any(
            _proc(pid, "stat")[0] not in ("", "Z", "X") and _proc(pid, "comm") != WORKER_DONE
            for pid in workers):
        time.sleep(0.1)


def _descendants(root: int) -> list[int]:
    """The processes below ``root``: joblib's workers are its children, submitit_local's jobs
    its grandchildren (under submitit's controller process)."""
    parents = {pid: _proc(pid, "stat")[1] for pid in _proc("*")}

    def below(pid: int) -> bool:
        seen = set()
        while pid > 1 and pid not in seen:
            seen.add(pid)
            pid = parents.get(pid, 0)
            if pid == root:
                return True
        return False

    return [pid for pid in parents if below(pid)]


def _proc(pid: int | str, what: str = ""):
    """``/proc`` facts: the pids (``pid="*"``), a process's ``comm`` (its name, ``""`` when
    gone) or ``stat`` (``(state, parent pid)``, ``("", 0)`` when gone)."""
    if pid == "*":
        return [int(p) for p in os.listdir("/proc") if p.isdigit()] if os.path.isdir("/proc") else []
    try:
        with open(f"/proc/{pid}/{what}") as f:
            text = f.read()
    except OSError:
        return ("", 0) if what == "stat" else ""
    if what == "comm":
        return text.strip()
    state, ppid = text.rsplit(")", 1)[1].split()[:2]  # after "(name)", which may hold spaces
    return state, int(ppid)


def _rename(name: str) -> None:
    """Set this process's name (what ``ps`` shows; how a worker signals its state)."""
    with contextlib.suppress(OSError):
        with open("/proc/self/comm", "w") as f:
            f.write(name)


def _in_a_job(frame: FrameType | None) -> bool:
    """Whether the interrupted code runs inside a job (``vpcframe.cli``'s job function)."""
    here = os.path.dirname(os.path.abspath(__file__))
    while frame is not None:
        if os.path.dirname(os.path.abspath(frame.f_code.co_filename)) == here:
            return True
        frame = frame.f_back
    return False


def worker_job_ended(exc: BaseException) -> None:
    """In a launcher worker whose job a signal ended (its run ended, its folder marked): start
    no other job there, and tell the sweep's process it may go on. A no-op elsewhere."""
    if _State.in_worker and isinstance(exc, JobInterrupted):
        _State.stopped_worker = True
        _rename(WORKER_DONE)


def _run_last_chance(signum: int) -> None:
    """Run the registered last-chance write in a thread, for at most :data:`LAST_CHANCE_S`
    (the main thread may hold a lock that write needs: it is not waited for beyond that)."""
    write = _State.last_chance
    if write is None:
        return
    worker = threading.Thread(target=write, args=(signum,), daemon=True)
    worker.start()
    worker.join(LAST_CHANCE_S)


def _handler(signum: int, frame: FrameType | None) -> None:
    if signum == STOP_WORKER:
        # A launcher worker asked to stop by its sweep's process: as SIGTERM; it starts no
        # other job and says when its job has unwound (worker_job_ended).
        _State.stopped_worker = True
        if _State.raised is not None:
            return  # already stopping (the terminal's Ctrl-C reached it too)
        if not _in_a_job(frame):
            _rename(WORKER_DONE)  # idle between jobs: nothing to end
            return
        signum = signal.SIGTERM
    if _State.raised is not None:
        # Already unwinding (ending the MLflow run...): a second signal means "now", after a
        # bounded last-chance write of the run's end and the job folder's marker.
        sys.stderr.write(f"vpcframe: {signal.Signals(signum).name} again: exiting at once\n")
        sys.stderr.flush()
        _run_last_chance(_State.raised)
        os._exit(128 + _State.raised)
    if _State.defer_depth > 0:
        _State.pending = signum
        return
    _State.raised = signum
    if _State.sweep_parent:
        _stop_workers(signum)
    if _State.soft_stop is not None:
        # Logged (stdout and the job log), so stderr keeps its single final line.
        logging.getLogger("vpcframe").warning(
            "%s received: stopping at the end of this training batch", signal.Signals(signum).name)
        _State.soft_stop()
        return
    raise JobInterrupted(signum)


def install(sweep_parent: bool = False) -> bool:
    """Install the handlers (idempotent). Returns False outside the main thread.

    ``sweep_parent`` (the ``vpcframe`` command's own process, before Hydra runs): a signal
    first stops the launcher's worker processes, if any (joblib), and waits for them, up to
    :data:`WORKERS_WAIT_S`, so that each ends its job's run ``KILLED``; then it raises. A job
    (``sweep_parent=False``) run in such a worker also handles :data:`STOP_WORKER`.
    """
    if threading.current_thread() is not threading.main_thread():
        return False
    if sweep_parent:
        os.environ[MAIN_PID_ENV] = str(os.getpid())
    in_worker = os.environ.get(MAIN_PID_ENV, str(os.getpid())) != str(os.getpid())
    if in_worker and _State.stopped_worker:
        raise JobInterrupted(signal.SIGTERM)  # the sweep is stopping: no new job here
    for signum in (*HANDLED, STOP_WORKER) if in_worker else HANDLED:
        signal.signal(signum, _handler)
    if not sweep_parent:  # #23: submitit's time-limit signal in a SLURM job, handled as SIGTERM
        from vpcframe.cli.slurm_requeue import take_over

        take_over(_handler)
    if in_worker:
        _rename(WORKER_NAME)
    _State.in_worker = in_worker
    _State.sweep_parent = sweep_parent
    _State.installed = True
    _State.raised = None
    _State.pending = None
    _State.soft_stop = None
    _State.last_chance = None
    return True


def on_exit_at_once(write: Callable[[int], None] | None) -> None:
    """Register what an immediate exit (a second signal) still does, bounded by
    :data:`LAST_CHANCE_S`: ``write(signum)`` ends the run and marks the job folder."""
    _State.last_chance = write


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """Hold SIGTERM/SIGINT back inside the block; raise :class:`JobInterrupted` after it."""
    _State.defer_depth += 1
    try:
        yield
    finally:
        _State.defer_depth -= 1
    if _State.defer_depth == 0 and _State.pending is not None:
        signum, _State.pending = _State.pending, None
        _State.raised = signum
        raise JobInterrupted(signum)


def stop_softly(request_stop: Callable[[], None] | None) -> None:
    """While ``request_stop`` is set, a first signal calls it instead of raising (see the
    module docstring); ``None`` restores raising."""
    _State.soft_stop = request_stop


def received() -> int | None:
    """The signal this job received, if any."""
    return _State.raised


def report_and_exit(exc: JobInterrupted, detail: str = "") -> None:
    """Print the one line and exit with ``exc.exit_code``."""
    line = f"vpcframe: {exc} {detail}".rstrip()
    sys.stderr.write(line + "\n")
    sys.stderr.flush()
    sys.exit(exc.exit_code)


__all__ = ["HANDLED", "LAST_CHANCE_S", "MAIN_PID_ENV", "STOP_WORKER", "WORKERS_WAIT_S",
           "JobInterrupted", "deferred", "install", "on_exit_at_once",
           "received", "report_and_exit", "stop_softly", "worker_job_ended"]
