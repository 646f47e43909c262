"""Shared helpers of the extractor and feature-cache tests."""

from __future__ import annotations

import numpy as np
import pytest

from vpcframe.types import Poses, Session


def make_session(n: int = 10, size: int = 32, seed: int = 0, fingerprint: str | None = None,
                 name: str = "s") -> Session:
    """A session of ``n`` random ``size``² images with straight-line poses."""
    rng = np.random.default_rng(seed)
    images = rng.integers(0, 256, size=(n, size, size, 3), dtype=np.uint8)
    poses = Poses(
        utime=np.arange(n, dtype=np.int64) * 200_000,
        xy=np.stack([np.arange(n, dtype=np.float64), np.zeros(n)], axis=1),
        yaw=np.zeros(n),
    )
    return Session(name, poses, images, fingerprint or f"random-{n}-{size}-{seed}")


@pytest.fixture
def session_factory():
    return make_session
