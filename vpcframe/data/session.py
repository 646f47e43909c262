"""Assembling a :class:`~vpcframe.types.Session` from cached images and their poses."""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import numpy as np

from vpcframe.data.image_cache import CachedImages
from vpcframe.types import Poses, Session

#: How many file names a session's ``info`` lists at most (``bad_images``, ``missing_images``).
MAX_LISTED = 20


def session_fingerprint(kind: str, name: str, images_key: str, poses: Poses) -> str:
    """Hex SHA-256 of the loader kind, session name, image cache key (source files + resize
    parameters) and the exact pose arrays: it changes when any of them changes."""
    h = hashlib.sha256(f"{kind}\0{name}\0{images_key}\0".encode())
    for a in (poses.utime, poses.xy, poses.yaw):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def build_session(
    kind: str, name: str, poses: Poses, cached: CachedImages, info: dict[str, Any]
) -> Session:
    """The session of the images ``cached`` kept, ``poses`` being the pose of every *source*
    that was handed to the cache (rows not kept are dropped here)."""
    if len(poses) != len(cached.kept) + len(cached.bad):
        raise ValueError(
            f"{len(poses)} poses for {len(cached.kept) + len(cached.bad)} cached sources"
        )
    kept_poses = poses.subset(cached.kept)
    fingerprint = session_fingerprint(kind, name, cached.key, kept_poses)
    return Session(name=name, poses=kept_poses, images=cached.images, fingerprint=fingerprint,
                   info=info)


def cache_info(cached: CachedImages) -> dict[str, Any]:
    """The ``info`` entries every loader reports about its images: ``n_bad_images``,
    ``bad_images`` (at most :data:`MAX_LISTED` file names), ``n_images`` (kept), ``n_decoded``
    (decoded by this call, 0 when the cache was warm) and ``image_cache`` (its path)."""
    return {
        "n_bad_images": len(cached.bad),
        "bad_images": [Path(b).name for b in cached.bad[:MAX_LISTED]],
        "n_images": len(cached.kept),
        "n_decoded": cached.n_decoded,
        "image_cache": str(cached.path),
    }
