"""512 KiB held beside a local SQLite store, freed at a job's first disk-full error so that the
run can still be ended and its folder marked (docs/RELIABILITY.md, "A full disk").

The reserve is ``.<database name>.reserve.<host>.<pid>``; those of dead processes of this host
are removed by the next :func:`hold`. Best effort: without room for it, a job holds none.
"""

from __future__ import annotations

import errno
import os
import socket
from pathlib import Path

RESERVE_BYTES = 512 * 1024
_held: list[Path] = []


def disk_full(exc: BaseException | None) -> bool:
    """Whether ``exc`` or an exception it comes from says the disk is full."""
    for _ in range(8):
        if exc is None:
            return False
        text = str(exc).lower()
        if getattr(exc, "errno", None) in (errno.ENOSPC, errno.EDQUOT) or "disk is full" in text \
                or "no space left" in text:
            return True
        exc = exc.__cause__ or exc.__context__
    return False


def hold(database: Path | None) -> None:
    """Hold :data:`RESERVE_BYTES` beside ``database`` (``None``, a remote store: nothing)."""
    if database is None:
        return
    host = socket.gethostname().replace(".", "_") or "host"
    prefix = f".{Path(database).name}.reserve.{host}."
    for stale in Path(database).parent.glob(prefix + "*"):
        try:
            os.kill(int(stale.name.rsplit(".", 1)[1]), 0)
        except ProcessLookupError:
            stale.unlink(missing_ok=True)
        except (ValueError, PermissionError):
            pass
    path = Path(database).with_name(f"{prefix}{os.getpid()}")
    try:
        with open(path, "wb") as f:  # written, not sparse: the blocks are really taken
            f.write(bytes(RESERVE_BYTES))
            os.fsync(f.fileno())
    except OSError:
        path.unlink(missing_ok=True)
        return
    _held.append(path)


def release() -> bool:
    """Free the reserves this process holds; whether there was one."""
    freed = bool(_held)
    while _held:
        _held.pop().unlink(missing_ok=True)
    return freed


def release_on_disk_full(exc: BaseException) -> bool:
    """Free the reserves if ``exc`` says the disk is full; whether any was freed."""
    return disk_full(exc) and release()
