"""Resume checkpoints kept with their size and SHA-256, so that a damaged one is never loaded.

A resume folder holds ``last.ckpt``, ``previous.ckpt`` and ``state.json`` (``run_id``, and a
record ``{size, sha256, global_step, epoch}`` per checkpoint). :func:`commit` replaces files so
that a kill at any instant leaves each file matching a record; :func:`choose` returns the
newest matching file, removing a damaged one and saying so in one log line.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import logging
import os
import zipfile
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)

LAST, PREVIOUS, STATE = "last.ckpt", "previous.ckpt", "state.json"


def sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def read_state(folder: Path) -> dict[str, Any]:
    try:
        state = json.loads((Path(folder) / STATE).read_text())
    except (OSError, ValueError):
        return {}
    return state if isinstance(state, dict) else {}


def _records(folder: Path) -> list[dict[str, Any]]:
    return [r for r in read_state(folder).get("checkpoints", []) if isinstance(r, dict)]


def _write_state(folder: Path, run_id: str | None, records: list[dict[str, Any]]) -> None:
    tmp = folder / f".{STATE}.{os.getpid()}.tmp"
    tmp.write_text(json.dumps({"run_id": run_id, "checkpoints": records}))
    os.replace(tmp, folder / STATE)


def commit(folder: Path, tmp: Path, run_id: str | None, info: dict[str, int]) -> Path:
    """Make the finished file ``tmp`` (in ``folder``) ``last.ckpt``; the former one becomes
    ``previous.ckpt``. ``info`` (global step, epoch) goes into its record."""
    record, records = {"size": tmp.stat().st_size, "sha256": sha256(tmp), **info}, _records(folder)
    if (folder / LAST).exists():
        os.replace(folder / LAST, folder / PREVIOUS)
    _write_state(folder, run_id, [*records[-2:], record])  # old and new: a kill now is safe
    os.replace(tmp, folder / LAST)
    _write_state(folder, run_id, [*records[-1:], record])
    return folder / LAST


def unreadable(path: Path) -> str | None:
    """Why checkpoint file ``path`` cannot be read (``None``: its zip entries pass their CRC)."""
    try:
        with zipfile.ZipFile(path) as archive:
            bad = archive.testzip()
    except (OSError, zipfile.BadZipFile, EOFError) as exc:
        return f"not a complete checkpoint ({exc})"
    return f"entry {bad} is corrupt" if bad else None


def _problem(path: Path, records: list[dict[str, Any]]) -> str | None:
    if not records:
        return unreadable(path)  # written before records were kept
    size = path.stat().st_size
    same_size = [r for r in records if r.get("size") == size]
    if not same_size:
        return f"{size} bytes, {' or '.join(str(r.get('size')) for r in records)} expected"
    if sha256(path) not in {r.get("sha256") for r in same_size}:
        return "SHA-256 does not match"
    return None


def choose(folder: Path) -> Path | None:
    """The newest intact checkpoint in ``folder`` (``None``: start from scratch)."""
    records, damaged = _records(folder), []
    for path in (Path(folder) / LAST, Path(folder) / PREVIOUS):
        if not path.is_file():
            continue
        why = _problem(path, records)
        if why is None:
            if damaged:
                log.warning("resume checkpoint %s is damaged (%s): resuming from %s instead",
                            *damaged[0], path)
            return path
        damaged.append((path, why))
        path.unlink(missing_ok=True)
    if damaged:
        log.warning("resume checkpoint %s is damaged (%s) and no earlier one is intact: "
                    "starting the fit from scratch", *damaged[0])
    return None


def lock_folder(folder: Path) -> Any:
    """Hold ``folder``'s lock while the returned file is open; a second process resuming the
    same config gets a one-line ``ValueError`` (both would run the fit to a FINISHED run)."""
    folder.mkdir(parents=True, exist_ok=True)
    handle = open(folder / ".lock", "a+")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.seek(0)
        holder = handle.read().strip() or "another process"
        handle.close()
        raise ValueError(f"resume=true: {holder} is already resuming this config from "
                         f"{folder}; wait for it to end") from None
    handle.truncate(0)
    handle.write(f"process {os.getpid()}")
    handle.flush()
    return handle
