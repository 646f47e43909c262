"""Resume checkpoints kept with their size and SHA-256, so that a damaged one is never loaded.

A resume folder holds ``last.ckpt``, ``previous.ckpt`` (the one before it) and ``state.json``:
``{"run_id": <MLflow run that wrote them>, "checkpoints": [{"size", "sha256", "global_step",
"epoch"}, ...]}``. :func:`commit` puts a new checkpoint in place so that a process killed at
any instant leaves at least one file that matches a record (or none, for the first one);
:func:`choose` returns the newest file that matches one, saying in one log line when it had
to skip a damaged one (truncated by a full disk or a kill, overwritten...).
"""

from __future__ import annotations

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


def _write_state(folder: Path, state: dict[str, Any]) -> None:
    tmp = folder / f".{STATE}.{os.getpid()}.tmp"
    tmp.write_text(json.dumps(state))
    os.replace(tmp, folder / STATE)


def commit(folder: Path, tmp: Path, run_id: str | None, info: dict[str, int]) -> Path:
    """Make the finished checkpoint file ``tmp`` (in ``folder``) the new ``last.ckpt``; the
    former one becomes ``previous.ckpt``. ``info`` (global step, epoch) goes into its record."""
    record = {"size": tmp.stat().st_size, "sha256": sha256(tmp), **info}
    records = [r for r in read_state(folder).get("checkpoints", []) if isinstance(r, dict)]
    last = folder / LAST
    if last.exists():
        os.replace(last, folder / PREVIOUS)
    # Old and new records together: whatever step a kill interrupts, each file on disk still
    # matches one of them.
    _write_state(folder, {"run_id": run_id, "checkpoints": [*records[-2:], record]})
    os.replace(tmp, last)
    _write_state(folder, {"run_id": run_id, "checkpoints": [*records[-1:], record]})
    return last


def _problem(path: Path, records: list[dict[str, Any]]) -> str | None:
    """Why ``path`` cannot be trusted (``None``: it can)."""
    size = path.stat().st_size
    if records:
        same_size = [r for r in records if r.get("size") == size]
        if not same_size:
            expected = " or ".join(str(r.get("size")) for r in records)
            return f"{size} bytes, {expected} expected"
        if sha256(path) not in {r.get("sha256") for r in same_size}:
            return "SHA-256 does not match"
        return None
    return unreadable(path)  # written before checksums were recorded: the zip's own CRCs


def unreadable(path: Path) -> str | None:
    """Why the checkpoint file ``path`` cannot be read (``None``: its zip entries and their
    CRC-32 are intact). Cheap next to loading it; used for files without a record."""
    try:
        with zipfile.ZipFile(path) as archive:
            bad = archive.testzip()
    except (OSError, zipfile.BadZipFile, EOFError) as exc:
        return f"not a complete checkpoint ({exc})"
    return f"entry {bad} is corrupt" if bad else None


def lock_folder(folder: Path) -> Any:
    """Hold ``folder``'s lock for as long as the returned file stays open (the process's
    life at most); a second process resuming the same config gets a one-line ``ValueError``
    (two resumes at once would both run the fit to a FINISHED run)."""
    import fcntl

    folder.mkdir(parents=True, exist_ok=True)
    handle = open(folder / ".lock", "a+")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.seek(0)
        owner = handle.read().strip() or "another process"
        handle.close()
        raise ValueError(f"resume=true: {owner} is already resuming this config from {folder}; "
                         f"wait for it to end") from None
    handle.truncate(0)
    handle.write(f"process {os.getpid()}")
    handle.flush()
    return handle


def choose(folder: Path) -> Path | None:
    """The newest intact checkpoint in ``folder`` (``None``: start from scratch); a damaged
    file is removed and reported in one warning line."""
    folder = Path(folder)
    records = [r for r in read_state(folder).get("checkpoints", []) if isinstance(r, dict)]
    damaged: list[str] = []
    for name in (LAST, PREVIOUS):
        path = folder / name
        if not path.is_file():
            continue
        why = _problem(path, records)
        if why is None:
            if damaged:
                log.warning("resume checkpoint %s is damaged (%s): resuming from %s instead",
                            damaged[0], "; ".join(damaged[1:]), path)
            return path
        damaged += [str(path), why]
        path.unlink(missing_ok=True)
    if damaged:
        log.warning("resume checkpoint %s is damaged (%s) and no earlier one is intact: "
                    "starting the fit from scratch", damaged[0], "; ".join(damaged[1::2]))
    return None


__all__ = ["LAST", "PREVIOUS", "STATE", "choose", "commit", "lock_folder", "read_state", "sha256",
           "unreadable"]
