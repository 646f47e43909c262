"""Content-addressed cache of appearance descriptors.

An entry is ``cache_dir/features/<key>.npy`` (the ``(N, D)`` float32 array) plus
``<key>.json`` (its manifest). ``key`` is a hash of the *key inputs*: the session's content
(``session.fingerprint`` and image shape), the extractor's fingerprint (weights,
preprocessing, descriptor options) and the memory format of the model's input. So a sweep over
strategies and K computes each session's descriptors once, including when its jobs run in
parallel processes. Keys, locking, atomic writes and the manifest are those of the one cache
primitive, :mod:`vpcframe.storage`.

Computing and reading give the same result *and leave the same global random state*:
extraction runs inside :func:`isolated_global_rng` (iterating a DataLoader draws a seed from
torch's global generator), so the stages after it (head initialisation, augmentation) do not
depend on whether the descriptors came from the cache.

An entry whose array cannot be read or disagrees with its manifest (shape, dtype, size, SHA-256
of the file, key inputs) is recomputed, with a :class:`FeatureCacheWarning`.
"""

from __future__ import annotations

import contextlib
import datetime as dt
import logging
import random
import time
import warnings
from pathlib import Path
from typing import Any, Iterator

import numpy as np
import torch

from vpcframe import __version__, storage
from vpcframe.features.batching import check_batching
from vpcframe.features.extract import extract_descriptors
from vpcframe.plugins.contracts import Extractor
from vpcframe.types import Session

log = logging.getLogger(__name__)

#: Version of the entry layout; part of the key (2: the manifest of :mod:`vpcframe.storage`).
CACHE_FORMAT = 2
MANIFEST_KIND = "features"
#: Memory format in which the descriptor model gets its input (see
#: :func:`~vpcframe.features.extract.extract_descriptors`); part of the key, because it changes
#: descriptors at float rounding. Entries written before it was added were NCHW.
INPUT_MEMORY_FORMAT = "channels_last"
FEATURES_SUBDIR = "features"


class FeatureCacheWarning(UserWarning):
    """A cache entry was unreadable or inconsistent and is being recomputed."""


def key_inputs(extractor: Extractor, session: Session) -> dict[str, Any]:
    """The JSON-able facts that determine a session's descriptors (hashed into the key)."""
    return {
        "format": CACHE_FORMAT,
        "session": {
            "fingerprint": session.fingerprint,
            "shape": list(session.images.shape),
            "dtype": str(session.images.dtype),
        },
        "extractor": extractor.fingerprint(),
        "input_memory_format": INPUT_MEMORY_FORMAT,
    }


def cache_key(extractor: Extractor, session: Session) -> tuple[str, dict[str, Any]]:
    """``(key, key_inputs)``: the key is the first 32 hex digits of the inputs' SHA-256."""
    inputs = key_inputs(extractor, session)
    return storage.content_key(inputs, f"{type(extractor).__name__}.fingerprint()")[:32], inputs


def entry_paths(cache_dir: Path, key: str) -> tuple[Path, Path, Path]:
    """``(array .npy, manifest .json, lock file)`` of an entry."""
    folder = Path(cache_dir) / FEATURES_SUBDIR
    return folder / f"{key}.npy", folder / f"{key}.json", folder / f"{key}.lock"


def _read_entry(npy: Path, manifest: Path, key: str, inputs: dict[str, Any],
                shape: tuple[int, int]) -> np.ndarray | None:
    """The entry's array, ``None`` when there is none; raises
    :class:`~vpcframe.storage.BrokenEntry` when one exists but is broken."""
    meta = storage.check_manifest(manifest, kind=MANIFEST_KIND, version=CACHE_FORMAT, key=key,
                                  inputs=inputs, data=[npy])
    if meta is None:
        return None
    if npy.name not in meta["files"]:
        raise storage.BrokenEntry(f"manifest {manifest.name} does not list {npy.name}")
    try:
        array = np.load(npy, allow_pickle=False)
    except (OSError, ValueError, EOFError) as exc:
        raise storage.BrokenEntry(f"{npy.name} is unreadable or truncated ({exc})") from None
    if array.dtype != np.float32 or array.shape != shape:
        raise storage.BrokenEntry(f"{npy.name} holds {array.shape} {array.dtype}, expected {shape} float32")
    return array


@contextlib.contextmanager
def isolated_global_rng() -> Iterator[None]:
    """Run the block with torch's (CPU), NumPy's and Python's global random states restored
    afterwards, so that whatever it draws leaves no trace on later stages."""
    np_state, py_state = np.random.get_state(), random.getstate()
    with torch.random.fork_rng(devices=[]):
        try:
            yield
        finally:
            np.random.set_state(np_state)
            random.setstate(py_state)


def _write_entry(npy: Path, manifest: Path, key: str, inputs: dict[str, Any],
                 session: Session, array: np.ndarray, seconds: float) -> None:
    # Data first, manifest second: the manifest commits the entry.
    storage.atomic_write(npy, lambda f: np.save(f, array, allow_pickle=False))
    storage.write_manifest(
        manifest, kind=MANIFEST_KIND, version=CACHE_FORMAT, key=key, inputs=inputs, files=[npy],
        session_name=session.name, shape=list(array.shape), dtype=str(array.dtype),
        nbytes=int(array.nbytes),
        created=dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
        compute_seconds=round(seconds, 3), vpcframe_version=__version__,
    )


def compute_descriptors(
    extractor: Extractor,
    session: Session,
    cache_dir: Path,
    batch_size: int = 32,
    num_workers: int = 0,
    progress: bool = True,
    *,
    device: Any = None,
    engine: str = "auto",
) -> np.ndarray:
    """``(N, D)`` float32 descriptors of ``session``'s images, computed at most once.

    Args:
        extractor: the appearance extractor (its ``fingerprint()`` is part of the key).
        session: ``session.fingerprint`` and the image shape identify its content.
        cache_dir: root of the cache; entries go to ``cache_dir/features/``.
        batch_size, num_workers, progress, device, engine: as in
            :func:`~vpcframe.features.extract.extract_descriptors` (they change the values at
            most at float rounding, so they are not part of the key).

    Returns:
        The descriptors, row ``i`` for image ``i``, ``D = extractor.descriptor_dim``.

    Concurrent callers with the same key (threads or processes) compute once: the first takes
    the entry's file lock and computes, the others wait for it and read its result.
    """
    check_batching(batch_size, num_workers)
    key, inputs = cache_key(extractor, session)
    shape = (len(session), int(extractor.descriptor_dim))
    npy, manifest, lock_path = entry_paths(Path(cache_dir), key)

    label = getattr(extractor.config, "name", "") or type(extractor).__name__

    looks: list[int] = []

    def load() -> np.ndarray | None:  # called once without the lock, then once under it
        looks.append(1)
        array = _read_entry(npy, manifest, key, inputs, shape)
        if array is not None and len(looks) == 1:
            log.info("%s features of %s read from cache %s", label, session.name, npy)
        elif array is not None:
            log.info("features of %s read from cache %s (computed by another process)",
                     session.name, npy)
        return array

    def broken(problem: str) -> None:
        warnings.warn(
            f"feature cache entry {npy.parent / key}.* is broken ({problem}); recomputing it",
            FeatureCacheWarning,
            stacklevel=4,
        )

    def create() -> np.ndarray:
        log.info("computing %s features of %s (%d images)", label, session.name, shape[0])
        t0 = time.perf_counter()
        with isolated_global_rng():
            array = extract_descriptors(
                extractor, session.images, batch_size=batch_size, num_workers=num_workers,
                progress=progress, device=device, engine=engine,
                desc=f"{label} features {session.name}",
                channels_last=INPUT_MEMORY_FORMAT == "channels_last",
            )
        _write_entry(npy, manifest, key, inputs, session, array, time.perf_counter() - t0)
        return array

    return storage.get_or_create(lock_path, load, create, on_broken=broken)
