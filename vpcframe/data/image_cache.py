"""Decode-once image cache: a list of image files → one read-only ``(K, S, S, 3)`` uint8 memmap.

The cache file is ``<cache_dir>/images/<label>-s<size>-<key[:20]>.npy`` with a JSON manifest
(``.json``) that records which sources decoded and which did not, and the size and SHA-256 of
the ``.npy`` file (checked on every open: a zeroed, truncated or otherwise damaged entry is
rebuilt, never used). The key is the SHA-256 of the canonical JSON of

* every source file's *content identity*, in order: its path relative to the sources' common
  folder, its size, and the SHA-256 of its first and last 4 KiB (see
  :func:`source_signature`), and
* the :class:`~vpcframe.data.image_io.ImageTransform` (size, rotation, resampling filter),

so editing, adding, removing or reordering a file, or asking for another size, builds a new
cache, while moving or copying the dataset folder (absolute paths and modification times
change, content does not) reuses it without decoding a single image.

Keys, the file lock (``<name>.lock``: parallel jobs of a Hydra sweep build it once), the
re-check under the lock, the atomic writes (temporary file next to the target, ``fsync``,
rename) and the manifest (renamed last: the commit marker) are those of the one cache
primitive, :mod:`vpcframe.storage`. The array is written row by row with ordinary file writes
into its temporary file (after a check that the folder has room for it: a full disk is one
line naming the folder, the bytes needed and free, never a SIGBUS) and readers open it with
``mmap_mode="r"``: the images are held once, by the page cache.

Undecodable sources follow ``on_bad_image``: ``"skip"`` leaves them out (logged with a warning
and listed in :attr:`CachedImages.bad`), ``"error"`` raises
:class:`~vpcframe.data.errors.BadImageError` naming the first one (also when the cache built
earlier under ``"skip"`` recorded it).
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import logging
import os
import re
import shutil
from collections.abc import Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vpcframe import storage
from vpcframe.data import image_io
from vpcframe.data.errors import BadImageError, MissingDataError
from vpcframe.data.params import BAD_IMAGE_POLICIES

log = logging.getLogger(__name__)

#: Bumped when the on-disk format or the decoding changes meaning (3: the manifest of
#: :mod:`vpcframe.storage`).
CACHE_FORMAT = 3
MANIFEST_KIND = "images"
#: Bytes read from each end of a source file for its content identity.
IDENTITY_BYTES = 4096


@dataclass(frozen=True)
class CachedImages:
    """The result of :func:`load_or_build`.

    Attributes:
        images: ``(K, S, S, 3)`` uint8, upright, read-only memory map (in-memory when ``K == 0``).
        kept: ``(K,)`` int64 indices into the ``sources`` passed in, increasing: row ``k`` of
            ``images`` is ``sources[kept[k]]``.
        bad: paths of the sources that could not be decoded (skipped), in source order.
        key: hex SHA-256 cache key (sources + transform); use it in fingerprints.
        path: the ``.npy`` file (``None`` when nothing was cached because no image decoded).
        n_decoded: number of image decodes this call performed (0 when served from the cache).
    """

    images: np.ndarray
    kept: np.ndarray
    bad: tuple[str, ...]
    key: str
    path: Path | None
    n_decoded: int


def _common_folder(paths: Sequence[Path]) -> Path:
    if not paths:
        return Path("/")
    return Path(os.path.commonpath([str(p.parent) for p in paths]))


def _head_tail_sha256(path: Path, size: int) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        digest.update(f.read(IDENTITY_BYTES))
        if size > IDENTITY_BYTES:
            f.seek(max(IDENTITY_BYTES, size - IDENTITY_BYTES))
            digest.update(f.read(IDENTITY_BYTES))
    return digest.hexdigest()[:32]


def source_signature(sources: Sequence[Path]) -> list[tuple[str, int, str]]:
    """``(path relative to the sources' common folder, size in bytes, SHA-256 of the first and
    last IDENTITY_BYTES)`` of each source, in order: the content identity of the list, the
    same wherever the folder lives.

    Raises:
        MissingDataError: a source does not exist (the message names it).
    """
    paths = [Path(src).absolute() for src in sources]
    common = _common_folder(paths)
    out = []
    for p in paths:
        try:
            size = int(p.stat().st_size)
            identity = _head_tail_sha256(p, size)
        except FileNotFoundError:
            raise MissingDataError(f"image file not found: {p}") from None
        out.append((p.relative_to(common).as_posix(), size, identity))
    return out


def cache_key(sources: Sequence[Path], transform: image_io.ImageTransform) -> str:
    """The hex SHA-256 key of decoding ``sources`` with ``transform`` (stats every file)."""
    return storage.content_key({
        "format": CACHE_FORMAT,
        "transform": transform.cache_key(),
        "sources": source_signature(sources),
    })


def _safe_label(label: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", label).strip("._") or "images"


def load_or_build(
    sources: Sequence[Path],
    transform: image_io.ImageTransform,
    cache_dir: Path,
    *,
    label: str = "images",
    on_bad_image: str = "skip",
    num_workers: int | None = None,
    progress: bool = True,
) -> CachedImages:
    """Serve ``sources`` decoded with ``transform`` from the cache, building it if needed.

    Args:
        sources: image files, in the order the rows should have.
        transform: rotation and resize applied after decoding.
        cache_dir: the run's cache folder (the cache goes to ``cache_dir/images``).
        label: human-readable prefix of the cache file name (e.g. ``"nclt-2012-03-31-cam5"``).
        on_bad_image: ``"skip"`` or ``"error"`` (see the module docstring).
        num_workers: decoding threads (``None``: up to 4, bounded by the CPU count).
        progress: show a tqdm bar while decoding.

    Raises:
        ValueError: bad ``on_bad_image`` or ``num_workers``.
        MissingDataError: a source file does not exist.
        BadImageError: a source cannot be decoded and ``on_bad_image == "error"``.
    """
    if on_bad_image not in BAD_IMAGE_POLICIES:
        raise ValueError(f"on_bad_image must be 'skip' or 'error', got {on_bad_image!r}")
    if num_workers is not None and (not isinstance(num_workers, int) or num_workers < 1):
        raise ValueError(f"num_workers must be an integer >= 1 or None, got {num_workers!r}")
    sources = [Path(s) for s in sources]
    key = cache_key(sources, transform)
    folder = Path(cache_dir) / "images"
    folder.mkdir(parents=True, exist_ok=True)
    stem = f"{_safe_label(label)}-s{transform.image_size}-{key[:20]}"
    npy, meta_path = folder / f"{stem}.npy", folder / f"{stem}.json"

    inputs = _manifest_inputs(transform, len(sources))

    def load() -> CachedImages | None:
        return _open_cached(npy, meta_path, key, inputs, transform, on_bad_image)

    def broken(problem: str) -> None:
        log.warning("ignoring unusable image cache %s (%s); rebuilding it", npy, problem)

    def create() -> CachedImages:
        return _build(sources, transform, npy, meta_path, key, inputs, label, on_bad_image,
                      num_workers, progress)

    return storage.get_or_create(folder / f"{stem}.lock", load, create, on_broken=broken)


def _manifest_inputs(transform: image_io.ImageTransform, n_sources: int) -> dict:
    """The key inputs recorded in the manifest: the transform and the number of sources (each
    source's identity is hashed into the key, too long a list to record)."""
    return {"format": CACHE_FORMAT, "transform": transform.cache_key(), "n_sources": n_sources}


def _open_cached(npy: Path, meta_path: Path, key: str, inputs: dict,
                 transform: image_io.ImageTransform, on_bad_image: str) -> CachedImages | None:
    """The committed cache at ``npy``, ``None`` if absent; raises
    :class:`~vpcframe.storage.BrokenEntry` if unusable (then rebuilt)."""
    meta = storage.check_manifest(meta_path, kind=MANIFEST_KIND, version=CACHE_FORMAT, key=key,
                                  inputs=inputs, data=[npy])
    if meta is None:
        return None
    try:
        images = np.load(npy, mmap_mode="r")
        kept = np.asarray(meta["kept"], dtype=np.int64)
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise storage.BrokenEntry(f"{type(exc).__name__}: {exc}") from None
    size = transform.image_size
    expected = (len(kept), size, size, 3)
    if npy.name not in meta["files"] or images.dtype != np.uint8 or images.shape != expected:
        raise storage.BrokenEntry(f"shape {images.shape} {images.dtype} does not match its manifest")
    bad = tuple(meta.get("bad", []))
    if bad and on_bad_image == "error":
        reason = (meta.get("bad_reasons") or ["undecodable"])[0]
        raise BadImageError(Path(bad[0]), f"{reason} (recorded by the image cache)")
    return CachedImages(images, kept, bad, key, npy, n_decoded=0)


def _decode(item: tuple[Path, image_io.ImageTransform]) -> np.ndarray | BadImageError:
    path, transform = item
    try:
        return image_io.load_transformed(path, transform)
    except BadImageError as exc:
        return exc


def _decoded_in_order(
    sources: Sequence[Path], transform: image_io.ImageTransform, workers: int
) -> Iterator[np.ndarray | BadImageError]:
    """Decode ``sources`` on ``workers`` threads, yielding results in source order.

    At most a bounded window of images is in flight, so memory stays small for long lists.
    """
    window = max(8, 8 * workers)
    with ThreadPoolExecutor(max_workers=workers) as pool:
        for start in range(0, len(sources), window):
            chunk = [(p, transform) for p in sources[start:start + window]]
            yield from pool.map(_decode, chunk)


def _build(
    sources: Sequence[Path],
    transform: image_io.ImageTransform,
    npy: Path,
    meta_path: Path,
    key: str,
    inputs: dict,
    label: str,
    on_bad_image: str,
    num_workers: int | None,
    progress: bool,
) -> CachedImages:
    from tqdm.auto import tqdm  # here: listing the plugins imports this module, not asyncio

    n, size = len(sources), transform.image_size
    workers = num_workers or max(1, min(4, os.cpu_count() or 1))
    kept: list[int] = []
    bad: list[str] = []
    reasons: list[str] = []
    tmp = storage.temporary_path(npy)
    check_free_space(npy.parent, _HEADER_BYTES + n * size * size * 3)
    try:
        # Ordinary sequential writes, not a memmap: a full disk is then ENOSPC from write(2),
        # not a SIGBUS that kills the process (docs/RELIABILITY.md, "disk full").
        with _disk_full_names(npy.parent), open(tmp, "wb") as f:
            f.write(_npy_header(0, size))
            bar = tqdm(total=n, desc=f"decoding {label}", unit="img", disable=not progress)
            with bar:
                for i, result in enumerate(_decoded_in_order(sources, transform, workers)):
                    bar.update(1)
                    if isinstance(result, BadImageError):
                        if on_bad_image == "error":
                            raise result
                        log.warning("skipping undecodable image %s: %s", result.path,
                                    result.reason)
                        bad.append(str(Path(sources[i]).absolute()))
                        reasons.append(result.reason)
                        continue
                    f.write(np.ascontiguousarray(result, dtype=np.uint8).data)
                    kept.append(i)
            f.seek(0)
            f.write(_npy_header(len(kept), size))  # the same length whatever the count
        if not kept:  # nothing to cache; the caller reports the empty session
            empty = np.zeros((0, size, size, 3), dtype=np.uint8)
            return CachedImages(empty, np.zeros(0, np.int64), tuple(bad), key, None, n_decoded=n)
        with _disk_full_names(npy.parent):
            storage.publish(tmp, npy)
            storage.write_manifest(meta_path, kind=MANIFEST_KIND, version=CACHE_FORMAT, key=key,
                                   inputs=inputs, files=[npy], label=label, kept=kept, bad=bad,
                                   bad_reasons=reasons)
    finally:
        tmp.unlink(missing_ok=True)
    images = np.load(npy, mmap_mode="r")
    return CachedImages(images, np.asarray(kept, np.int64), tuple(bad), key, npy, n_decoded=n)


#: Length of the ``.npy`` header written by :func:`_npy_header` (a multiple of 64, as numpy's).
_HEADER_BYTES = 128


def _npy_header(rows: int, size: int) -> bytes:
    """A version-1.0 ``.npy`` header of a C-order ``(rows, size, size, 3)`` uint8 array, padded
    to :data:`_HEADER_BYTES` whatever ``rows`` (so it can be rewritten once the count is known)."""
    text = repr({"descr": "|u1", "fortran_order": False, "shape": (rows, size, size, 3)})
    body_len = _HEADER_BYTES - 10  # magic (6) + version (2) + header length (2)
    body = text.encode("latin1").ljust(body_len - 1) + b"\n"
    if len(body) != body_len:
        raise ValueError(f"image cache: shape {(rows, size, size, 3)} too long for its header")
    return b"\x93NUMPY\x01\x00" + body_len.to_bytes(2, "little") + body


def check_free_space(folder: Path, needed: int) -> None:
    """Raise ``OSError(ENOSPC)`` naming ``folder``, the bytes ``needed`` and those free, when
    ``folder``'s file system has less than ``needed`` bytes free."""
    free = shutil.disk_usage(folder).free
    if free < needed:
        raise OSError(errno.ENOSPC, "No space left on device",
                      f"{folder} (the image cache needs {needed} bytes, {free} free)")


@contextlib.contextmanager
def _disk_full_names(folder: Path) -> Iterator[None]:
    """A disk-full ``OSError`` from the body names ``folder`` (write(2) names no file)."""
    try:
        yield
    except OSError as exc:
        if exc.errno in (errno.ENOSPC, errno.EDQUOT) and not exc.filename:
            raise OSError(exc.errno, exc.strerror, f"{folder} (writing the image cache)") from exc
        raise
