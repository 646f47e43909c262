"""Small real pieces for the discovery unit tests: an EfficientNet-Lite0 at 32 px and a
session of random images along a straight line."""

from __future__ import annotations

import numpy as np
import pytest
from omegaconf import OmegaConf

from vpcframe.plugins.registry import get_registry
from vpcframe.types import Poses, Session


def line_session(n: int, seed: int, name: str, size: int = 32) -> Session:
    rng = np.random.default_rng(seed)
    images = rng.integers(0, 256, size=(n, size, size, 3), dtype=np.uint8)
    poses = Poses(utime=np.arange(n, dtype=np.int64) * 200_000,
                  xy=np.stack([np.arange(n, dtype=float), np.zeros(n)], axis=1), yaw=np.zeros(n))
    return Session(name, poses, images, f"line-{n}-{seed}-{size}")


@pytest.fixture(scope="module")
def small_extractor():
    return get_registry().create(
        "extractor", OmegaConf.create({"name": "efficientnet_lite0", "image_size": 32}))
