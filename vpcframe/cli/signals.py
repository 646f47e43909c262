"""SIGTERM / SIGINT during a job: turn the signal into an exception that unwinds the job, so
its MLflow run is ended ``KILLED``, its folder is marked, and the process exits ``128 + signum``
(143 for SIGTERM, 130 for SIGINT) with one line on stderr.

Contract:

- :func:`install` (main thread only; a no-op elsewhere) replaces the SIGTERM and SIGINT
  handlers. The first signal raises :class:`JobInterrupted` in the main thread, wherever it
  is (data loading, world generation, extraction, Lightning's ``fit``, evaluation, plots).
  Lightning's own SIGTERM handler, installed during ``fit``, keeps ours in its chain, so the
  exception also leaves ``fit`` (Lightning would otherwise raise its ``SIGTERMException``, a
  bare ``SystemExit`` whose exit status is 0).
- A second signal while the job is already unwinding exits at once with the same status.
- :func:`deferred` holds signals back for a short critical section (creating the MLflow run)
  and raises on leaving it if one arrived.
- :func:`stop_softly` (used while Lightning fits, see
  :mod:`vpcframe.training.checkpoints`): the first signal only asks the fit to stop at the
  next batch boundary, so that a consistent checkpoint can be saved; Lightning then raises
  its ``SIGTERMException``, which the app turns into :class:`JobInterrupted` for the signal
  received (:func:`received`).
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
from types import FrameType
from typing import Callable, Iterator

#: The signals a job turns into :class:`JobInterrupted`.
HANDLED = (signal.SIGTERM, signal.SIGINT)


class JobInterrupted(BaseException):
    """The job received ``signum``; :attr:`exit_code` is ``128 + signum``."""

    def __init__(self, signum: int) -> None:
        self.signum = int(signum)
        super().__init__(f"interrupted by {self.signal_name}")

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


def _handler(signum: int, frame: FrameType | None) -> None:
    if _State.raised is not None:
        # Already unwinding (ending the MLflow run...): a second signal means "now".
        sys.stderr.write(f"vpcframe: {signal.Signals(signum).name} again: exiting at once\n")
        sys.stderr.flush()
        os._exit(128 + _State.raised)
    if _State.defer_depth > 0:
        _State.pending = signum
        return
    _State.raised = signum
    if _State.soft_stop is not None:
        # Logged (stdout and the job log), so stderr keeps its single final line.
        logging.getLogger("vpcframe").warning(
            "%s received: stopping at the end of this training batch", signal.Signals(signum).name)
        _State.soft_stop()
        return
    raise JobInterrupted(signum)


def install() -> bool:
    """Install the handlers (idempotent). Returns False outside the main thread."""
    if threading.current_thread() is not threading.main_thread():
        return False
    for signum in HANDLED:
        signal.signal(signum, _handler)
    _State.installed = True
    _State.raised = None
    _State.pending = None
    _State.soft_stop = None
    return True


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


__all__ = ["HANDLED", "JobInterrupted", "deferred", "install", "received", "report_and_exit",
           "stop_softly"]
