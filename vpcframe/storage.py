"""Content-addressed cache entries: computed once, never trusted half-written.

The feature cache (:mod:`vpcframe.features.cache`), the image cache
(:mod:`vpcframe.data.image_cache`) and the folders of dataset plugins
(:mod:`vpcframe.cached_folder`, e.g. the synthetic world of ``vpcframe_synthetic.generate``) all
store their results through this module:

1. **Key.** :func:`content_key` is the SHA-256 of the *canonical JSON* of the inputs
   (:func:`canonical_json`: sorted keys, no spaces, floats by their shortest round-trip ``repr``,
   ``-0.0`` written as ``0.0``, NaN and infinities refused), so equal inputs give equal keys on
   every machine and every run.
2. **Lock, then look again.** :func:`get_or_create` reads the entry without a lock (the fast
   path); when it is absent or broken it takes the entry's file lock (``filelock``) and reads it
   *again*, because another process may have finished it meanwhile: parallel jobs compute an
   entry once, the others wait and read it.
3. **Write atomically.** Every file is written under a temporary name in the same folder
   (:func:`temporary_path`), flushed and ``fsync``-ed, renamed into place with ``os.replace``,
   and the folder is ``fsync``-ed (:func:`atomic_write`, :func:`publish`), so a crash leaves the
   old state or the new one, never a mix.
4. **Manifest last.** The entry's manifest (:func:`write_manifest`: what it is (``kind``,
   ``version``), its key and inputs, and each file's size and SHA-256) is written after its
   files and is the commit marker. :func:`check_manifest` verifies all of it on every read; an
   entry that fails (no manifest, a truncated, grown, edited or missing file, other inputs, an
   older layout) raises :class:`BrokenEntry` and is recomputed, never used.

Units: sizes in bytes; checksums are lowercase hex SHA-256 of a file's bytes.
"""

from __future__ import annotations

import glob
import hashlib
import json
import os
import shutil
import uuid
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any, TypeVar

from filelock import FileLock

#: Layout of the manifest itself (its fields); a manifest of another layout is broken.
MANIFEST_VERSION = 1
_HASH_CHUNK = 1 << 20

T = TypeVar("T")


class BrokenEntry(Exception):
    """A cache entry exists but cannot be trusted; the message says why (one line)."""


def _stable(obj: Any) -> Any:
    """``obj`` with ``-0.0`` as ``0.0`` (equal numbers, one text)."""
    if isinstance(obj, float):
        return 0.0 if obj == 0.0 else obj
    if isinstance(obj, dict):
        return {k: _stable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_stable(v) for v in obj]
    return obj


def canonical_json(obj: Any, what: str = "cache key inputs") -> str:
    """The one text form of JSON-able ``obj`` (see the module docstring).

    Raises:
        TypeError: ``obj`` holds something that is not JSON (``what`` names it in the message),
            or a NaN / infinite float.
    """
    try:
        return json.dumps(_stable(obj), sort_keys=True, separators=(",", ":"), allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{what} must be JSON-able (str, numbers, lists, dicts): {exc}") from None


def content_key(obj: Any, what: str = "cache key inputs") -> str:
    """64 hex digits: the SHA-256 of :func:`canonical_json` of ``obj`` (callers may shorten it)."""
    return hashlib.sha256(canonical_json(obj, what).encode()).hexdigest()


def file_sha256(path: Path) -> str:
    """Hex SHA-256 of the bytes of ``path``, read in 1 MiB chunks (no full copy in memory)."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(_HASH_CHUNK), b""):
            digest.update(chunk)
    return digest.hexdigest()


def temporary_path(target: Path) -> Path:
    """A fresh name next to ``target`` (same folder, so the rename is atomic):
    ``.<stem>.<pid>.<random>.tmp<suffix>``. Temporaries of a stem are removed by
    :func:`remove_temporaries` once a writer holds the entry's lock."""
    target = Path(target)
    tag = f"{os.getpid()}.{uuid.uuid4().hex[:8]}"
    return target.with_name(f".{target.stem}.{tag}.tmp{target.suffix}")


def remove_temporaries(folder: Path, stem: str) -> None:
    """Remove what killed writers left of the entry ``stem`` in ``folder`` (files or folders
    named by :func:`temporary_path`). Call it holding the entry's lock."""
    for stale in Path(folder).glob(f".{glob.escape(stem)}.*.tmp*"):
        if stale.is_dir() and not stale.is_symlink():
            shutil.rmtree(stale, ignore_errors=True)
        else:
            stale.unlink(missing_ok=True)


def fsync_path(path: Path) -> None:
    """``fsync`` a file, or a folder's entry list (on systems that allow opening folders)."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # folders cannot be opened on some systems (Windows)
        if Path(path).is_dir():
            return
        raise
    try:
        os.fsync(fd)
    except OSError:
        if not Path(path).is_dir():
            raise
    finally:
        os.close(fd)


def _fsync_tree(root: Path) -> None:
    for folder, _dirs, files in os.walk(root):
        for name in files:
            fsync_path(Path(folder) / name)
        fsync_path(Path(folder))


def publish(tmp: Path, target: Path) -> None:
    """Move a finished temporary file or folder ``tmp`` to ``target`` for good: ``fsync`` its
    contents, replace ``target`` (a folder there is removed first), ``fsync`` the parent folder.
    """
    tmp, target = Path(tmp), Path(target)
    if tmp.is_dir():
        _fsync_tree(tmp)
        if target.is_dir():
            shutil.rmtree(target)
    else:
        fsync_path(tmp)
    os.replace(tmp, target)
    fsync_path(target.parent)


def atomic_write(path: Path, write: Callable[[Any], Any]) -> None:
    """Write ``path`` by calling ``write(f)`` on a binary file opened at a temporary name next to
    it, then :func:`publish` it. On any error the temporary file is removed and ``path`` is
    left as it was."""
    path = Path(path)
    tmp = temporary_path(path)
    try:
        with open(tmp, "wb") as f:
            write(f)
        publish(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_manifest(path: Path, *, kind: str, version: int, key: str, files: Iterable[Path],
                   inputs: Any = None, checksums: bool = True, **info: Any) -> dict[str, Any]:
    """Write (atomically) the manifest of an entry whose ``files`` are written and in place.

    Args:
        path: the manifest file; ``files`` are recorded relative to its folder.
        kind, version: what the entry is and the version of its layout.
        key: the entry's :func:`content_key`.
        files: the entry's files (each under the manifest's folder).
        inputs: the JSON-able key inputs, recorded and compared on read (``None``: not recorded).
        checksums: record each file's SHA-256 (else sizes only: for many large files whose
            reading on every open would cost too much).
        info: more JSON-able facts for people (never checked).

    Returns:
        The manifest written.
    """
    path = Path(path)
    records = {}
    for f in sorted(Path(p) for p in files):
        record: dict[str, Any] = {"size": f.stat().st_size}
        if checksums:
            record["sha256"] = file_sha256(f)
        records[f.relative_to(path.parent).as_posix()] = record
    manifest = {**info, "manifest_version": MANIFEST_VERSION, "kind": kind, "version": version,
                "key": key, "files": records}
    if inputs is not None:
        manifest["inputs"] = json.loads(canonical_json(inputs))
    text = json.dumps(manifest, indent=2, sort_keys=True)
    atomic_write(path, lambda f: f.write(text.encode()))
    return manifest


def check_manifest(path: Path, *, kind: str, version: int, key: str | None = None,
                   inputs: Any = None, data: Iterable[Path] = ()) -> dict[str, Any] | None:
    """The manifest at ``path`` once its entry is verified; ``None`` when there is no entry.

    Args:
        path: the manifest file.
        kind, version: what the entry must be.
        key, inputs: what it must have been computed from (``None``: not compared).
        data: the entry's data files or folders: if one exists without a manifest, the entry is
            broken (a writer died before committing), not absent.

    Raises:
        BrokenEntry: the manifest is unreadable or of another kind, version, key or inputs, or a
            file it lists is missing or differs in size or SHA-256.
    """
    path = Path(path)
    if not path.exists():
        for d in data:
            if Path(d).exists():
                raise BrokenEntry(f"{Path(d).name} has no manifest")
        return None
    try:
        meta = json.loads(path.read_text())
        files = meta["files"]
        found = (meta["manifest_version"], meta["kind"], meta["version"])
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise BrokenEntry(f"manifest {path.name} is unreadable ({type(exc).__name__}: {exc})") from None
    if found != (MANIFEST_VERSION, kind, version):
        raise BrokenEntry(f"manifest {path.name} is of {found}, expected "
                          f"{(MANIFEST_VERSION, kind, version)}")
    if key is not None and meta.get("key") != key:
        raise BrokenEntry(f"manifest {path.name} is of key {meta.get('key')}, expected {key}")
    if inputs is not None and meta.get("inputs") != json.loads(canonical_json(inputs)):
        raise BrokenEntry("manifest key inputs differ from the request")
    _check_files(path.parent, files)
    return meta


def _check_files(root: Path, files: Mapping[str, Any]) -> None:
    for rel, record in files.items():
        f = root / rel
        try:
            size = f.stat().st_size
        except OSError:
            raise BrokenEntry(f"{rel} is missing") from None
        if size != record.get("size"):
            raise BrokenEntry(f"{rel} is truncated or grown: {size} bytes, its manifest says "
                              f"{record.get('size')}")
        if "sha256" in record and file_sha256(f) != record["sha256"]:
            raise BrokenEntry(f"{rel} content does not match its manifest's SHA-256")


def get_or_create(lock: Path, load: Callable[[], T | None], create: Callable[[], T], *,
                  on_broken: Callable[[str], None] | None = None) -> T:
    """The entry ``load()`` returns, computing it with ``create()`` at most once across
    processes.

    ``load()`` returns the value, ``None`` when there is no entry, or raises
    :class:`BrokenEntry`. It is called without the lock first; if that gives nothing, the file
    lock ``lock`` (``<folder>/<stem>.lock``) is taken and ``load()`` is called again (another
    process may have created the entry meanwhile); only if that gives nothing either is
    ``create()`` called, still under the lock, after ``on_broken(reason)`` for a broken entry and
    after the temporaries that killed writers left of ``<stem>`` are removed
    (:func:`remove_temporaries`). ``create`` must write the entry (its manifest last) and return
    the value.
    """
    try:
        value = load()
    except BrokenEntry:
        value = None  # looked at again under the lock
    if value is not None:
        return value
    Path(lock).parent.mkdir(parents=True, exist_ok=True)
    with FileLock(str(lock)):
        try:
            value = load()
        except BrokenEntry as exc:
            if on_broken is not None:
                on_broken(str(exc))
            value = None
        if value is not None:
            return value
        remove_temporaries(Path(lock).parent, Path(lock).stem)
        return create()
