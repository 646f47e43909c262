"""How a job ends: its MLflow status, the marker left in its folder, and what the user sees.

- A signal (:class:`~vpcframe.cli.signals.JobInterrupted`, or a bare ``KeyboardInterrupt``)
  ends the run ``KILLED`` and writes ``<job_dir>/INTERRUPTED``.
- Any other exception ends it ``FAILED``, logs ``error.txt`` (the traceback) to the run and
  writes ``<job_dir>/FAILED``.
- A user error (bad parameter, missing or malformed input, pretrained weights that are not
  available offline, unreachable tracking store, disk full, unwritable folder) reaches the
  terminal as one line, ``vpcframe: error: <message>``,
  through Hydra's compact error path; ``HYDRA_FULL_ERROR=1`` shows the whole traceback.

The marker files hold one line (the reason) and tell a later run, a sweep report or a person
that the folder is partial.
"""

from __future__ import annotations

import contextlib
import errno
import logging
import signal
import sys
import traceback
from pathlib import Path
from typing import Callable, Iterator

from hydra.errors import CompactHydraException

from vpcframe.cli.signals import JobInterrupted
from vpcframe.data.errors import DataError
from vpcframe.tracking import names
from vpcframe.tracking.reachability import TrackingUnreachableError

INTERRUPTED_MARKER = "INTERRUPTED"
FAILED_MARKER = "FAILED"

#: ``OSError`` numbers reported as one line (the file system, not the code, is at fault).
_USER_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EACCES, errno.EPERM, errno.EROFS, errno.ENOENT}


class UserError(CompactHydraException):
    """A one-line error for the terminal; ``__cause__`` holds the original exception."""


def is_user_error(exc: BaseException) -> bool:
    """True for errors whose message is the whole story (see the module docstring)."""
    if isinstance(exc, (UserError, ValueError, DataError, TrackingUnreachableError)):
        return True
    weights = sys.modules.get("vpcframe.extractors.weights")  # loaded with any extractor
    if weights is not None and isinstance(exc, weights.WeightsError):
        return True  # pretrained weights missing offline, a weights file unreadable or for another network
    calls = sys.modules.get("vpcframe.plugins.calls")
    if calls is not None and isinstance(exc, calls.PluginCallError) and exc.__cause__ is not None:
        return is_user_error(exc.__cause__)  # a plugin stopped by bad input (its message names it)
    return isinstance(exc, OSError) and exc.errno in _USER_ERRNOS


def one_line(exc: BaseException) -> str:
    """``exc``'s message on one line (a disk-full error says so)."""
    if isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT):
        where = f" writing {exc.filename}" if exc.filename else ""
        text = f"no space left on device{where}"
    elif isinstance(exc, OSError) and exc.filename:
        text = f"{exc.strerror or exc}: {exc.filename}"
    else:
        text = str(exc) or type(exc).__name__
    return " ".join(text.split())


def as_user_error(exc: BaseException, redact: Callable[[str], str] = str) -> UserError:
    # Raised through Hydra (in a sweep), Hydra adds its own lines around it; a single run
    # prints it alone (vpcframe.cli.app._user_error).
    return UserError(f"vpcframe: error: {redact(one_line(exc))}")


def as_interrupt(exc: BaseException) -> BaseException:
    """Lightning's ``SIGTERMException`` (a bare ``SystemExit``, exit status 0, raised when
    SIGTERM reached ``fit`` without vpcframe's handler) as :class:`JobInterrupted`. Lightning
    is not imported for it: an exception from before the fit cannot be one."""
    from vpcframe.cli import signals

    exceptions = sys.modules.get("pytorch_lightning.utilities.exceptions")
    if exceptions is not None and isinstance(exc, exceptions.SIGTERMException):
        return JobInterrupted(signals.received() or signal.SIGTERM)
    return exc


def mlflow_status(exc: BaseException) -> str:
    """``KILLED`` or ``FAILED``: the status the job's run ends with after ``exc``
    (:func:`vpcframe.tracking.mlflow_run.run_status`, the one rule)."""
    from vpcframe.tracking.mlflow_run import run_status  # mlflow: not for `vpcframe --help`

    return run_status(exc)


def mark_job_dir(job_dir: Path, exc: BaseException, redact: Callable[[str], str] = str) -> Path | None:
    """Write the INTERRUPTED / FAILED marker into ``job_dir`` (best effort: a full disk or a
    removed folder must not hide the original error). Returns the marker's path."""
    name = INTERRUPTED_MARKER if mlflow_status(exc) == "KILLED" else FAILED_MARKER
    path = Path(job_dir) / name
    try:
        path.write_text(redact(f"{type(exc).__name__}: {one_line(exc)}") + "\n")
    except OSError:
        return None
    return path


def record_failure(exc: BaseException, run, job_dir: Path,
                   redact: Callable[[str], str] = str) -> str:
    """Mark the folder, log the traceback of a crash to the run; return the MLflow status."""
    status = mlflow_status(exc)
    mark_job_dir(job_dir, exc, redact)
    if status == "FAILED" and run is not None:
        try:
            run.log_text(redact(traceback.format_exc()), names.ERROR_ARTIFACT)
        except Exception:  # the store may be the thing that failed; the status still matters
            pass
    return status


def on_run_started(run, job_dir: Path, redact: Callable[[str], str] = str) -> None:
    """Once the job's run exists: tag it with its owner process; register the last-chance
    write of an immediate exit (:func:`vpcframe.cli.signals.on_exit_at_once`: the marker, the
    run ended ``KILLED``); end the store's runs whose owner is gone (:mod:`vpcframe.tracking.owner`;
    a failure there is a warning, never the job's end)."""
    from vpcframe.cli import signals
    from vpcframe.tracking.owner import end_stale_runs, owner_tags

    def last_chance(signum: int) -> None:
        mark_job_dir(job_dir, JobInterrupted(signum), redact)
        with contextlib.suppress(Exception):  # the store may be locked by the main thread
            run.end("KILLED")

    run.set_tags(owner_tags())
    signals.on_exit_at_once(last_chance)
    try:
        end_stale_runs(run.tracking_uri)
    except Exception as exc:
        logging.getLogger("vpcframe").warning("could not check the store for stale runs: %s",
                                              redact(one_line(exc)))


@contextlib.contextmanager
def recorded(run, job_dir: Path, redact: Callable[[str], str] = str) -> Iterator[None]:
    """On an exception leaving the block, :func:`record_failure` (the folder's marker; for a
    crash, ``error.txt`` on ``run``), then the exception goes on. Nest it inside ``with run``
    so that the traceback is logged before the run ends."""
    try:
        yield
    except BaseException as caught:
        from vpcframe.tracking.space_reserve import release_on_disk_full

        release_on_disk_full(caught)  # reliab-b #27.5: room for the marker and the run's end
        record_failure(as_interrupt(caught), run, job_dir, redact)
        raise


__all__ = ["FAILED_MARKER", "INTERRUPTED_MARKER", "UserError", "as_interrupt", "as_user_error",
           "is_user_error", "mark_job_dir", "mlflow_status",
           "on_run_started", "one_line", "record_failure", "recorded"]
