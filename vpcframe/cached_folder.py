"""A folder of many files built once and reused, on the one cache primitive
(:mod:`vpcframe.storage`): what a dataset plugin that generates or converts its data uses
(``vpcframe-synthetic`` builds its worlds with it). Public as :func:`vpcframe.api.cached_folder`.
"""

from __future__ import annotations

import logging
import shutil
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from vpcframe import storage

log = logging.getLogger(__name__)

#: The manifest of a cached folder, written last (its presence means the folder is whole).
MANIFEST_NAME = "COMPLETE.json"


def cached_folder(folder: Path, build: Callable[[Path], Mapping[str, Any] | None], *, kind: str,
                  version: int, inputs: Any, what: str = "cached folder") -> Path:
    """``folder``, holding the files ``build`` wrote, built at most once across processes.

    ``build(tmp)`` writes every file of the entry into ``tmp`` (a fresh empty folder next to
    ``folder``, so the final rename is atomic) and may return JSON-able facts recorded in the
    manifest for people. The entry is identified by ``kind`` (what it is), ``version`` (raise it
    when the same ``inputs`` would give other files) and ``inputs`` (JSON-able; their
    :func:`~vpcframe.storage.content_key` and themselves are recorded). Then the manifest
    :data:`MANIFEST_NAME` (each file's size) is written last, the folder ``fsync``-ed and renamed
    into place under a file lock ``<parent>/<stem>.lock``: parallel callers build it once, the
    others wait and reuse it. A folder whose manifest is missing, of another kind, version or
    inputs, or that lists a missing or resized file, is built again (a warning names
    ``what`` and the reason), never reused; what a killed builder left is removed.

    Returns:
        ``folder``.
    """
    folder = Path(folder)
    key = storage.content_key(inputs, f"{what} inputs")

    def load() -> Path | None:
        meta = storage.check_manifest(folder / MANIFEST_NAME, kind=kind, version=version, key=key,
                                      inputs=inputs, data=[folder])
        return None if meta is None else folder

    def broken(problem: str) -> None:
        log.warning("%s %s cannot be reused (%s); building it again", what, folder, problem)

    def create() -> Path:
        tmp = storage.temporary_path(folder)
        try:
            tmp.mkdir(parents=True)
            log.debug("building %s %s", what, folder)
            info = dict(build(tmp) or {})
            files = [p for p in sorted(tmp.rglob("*")) if p.is_file()]
            storage.write_manifest(tmp / MANIFEST_NAME, kind=kind, version=version, key=key,
                                   inputs=inputs, files=files, checksums=False, **info)
            storage.publish(tmp, folder)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        return folder

    return storage.get_or_create(folder.parent / f"{folder.stem}.lock", load, create,
                                 on_broken=broken)


def is_cached_folder(folder: Path, *, kind: str, version: int) -> bool:
    """Whether ``folder`` is a whole :func:`cached_folder` entry of ``kind`` and ``version``: its
    manifest is readable and every file it lists is present with its recorded size."""
    try:
        return storage.check_manifest(Path(folder) / MANIFEST_NAME, kind=kind,
                                      version=version) is not None
    except storage.BrokenEntry:
        return False
