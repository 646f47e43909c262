"""A little disk space held back, so that a job on a full disk can still end its run.

When the disk of a local SQLite store fills during a job (writing plots, artifacts, a
checkpoint), ending the MLflow run needs room too: SQLite writes a rollback journal, the job
folder gets its ``FAILED`` marker. Without it the run stays ``RUNNING`` and the terminal fills
with tracebacks. So each job holds :data:`RESERVE_BYTES` in a file beside the database
(:func:`hold`); the first disk-full error of the job frees it (:func:`release_on_disk_full`),
which gives the end of the run room to be written; a normal end frees it too (:func:`release`).

The reserve file is ``.<database name>.reserve.<host>.<pid>``; reserves of dead processes of
this host are removed by the next :func:`hold`. Holding is best effort: with less free space
than the reserve, the job runs without one.
"""

from __future__ import annotations

import errno
import os
import socket
from pathlib import Path

#: Bytes held per job: far more than a run's end needs (a journal of a few pages, a marker).
RESERVE_BYTES = 512 * 1024

_held: dict[str, Path] = {}


def _disk_full(exc: BaseException | None) -> bool:
    """Whether ``exc`` (or an exception it was raised from) says the disk is full."""
    seen = 0
    while exc is not None and seen < 8:
        if isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT):
            return True
        if "disk is full" in str(exc).lower() or "no space left" in str(exc).lower():
            return True
        exc, seen = exc.__cause__ or exc.__context__, seen + 1
    return False


def _remove_dead(folder: Path, prefix: str, host: str) -> None:
    for path in folder.glob(f"{prefix}{host}.*"):
        try:
            os.kill(int(path.name.rsplit(".", 1)[1]), 0)
        except ProcessLookupError:
            path.unlink(missing_ok=True)
        except (ValueError, PermissionError):  # not ours to judge
            pass


def hold(database: Path | None) -> Path | None:
    """Hold :data:`RESERVE_BYTES` beside ``database`` (a SQLite store's file; ``None``: a
    remote store, nothing held). Returns the reserve file, or ``None`` when there is no room."""
    if database is None:
        return None
    database = Path(database)
    host = socket.gethostname().replace(".", "_") or "host"
    prefix = f".{database.name}.reserve."
    path = database.with_name(f"{prefix}{host}.{os.getpid()}")
    try:
        _remove_dead(database.parent, prefix, host)
        with open(path, "wb") as f:  # written, not sparse: the blocks are really taken
            f.write(bytes(RESERVE_BYTES))
            f.flush()
            os.fsync(f.fileno())
    except OSError:
        path.unlink(missing_ok=True)
        return None
    _held[str(database)] = path
    return path


def release() -> bool:
    """Free every reserve this process holds; whether there was one."""
    freed = False
    while _held:
        _, path = _held.popitem()
        path.unlink(missing_ok=True)
        freed = True
    return freed


def release_on_disk_full(exc: BaseException) -> bool:
    """Free the reserves if ``exc`` says the disk is full; whether any was freed."""
    return _disk_full(exc) and release()


__all__ = ["RESERVE_BYTES", "hold", "release", "release_on_disk_full"]
