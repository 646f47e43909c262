"""Same numbers however they were reached: descriptors computed or read from the cache leave
the same global random state, and whole runs give identical metrics (real processes)."""

from __future__ import annotations

import re

import numpy as np
import pytest
import torch
from reliability_helpers import TINY, run

from vpcframe.extractors.colorhist import ColorHistConfig, ColorHistExtractor
from vpcframe.features.cache import compute_descriptors
from vpcframe.types import Poses, Session


def _session(n: int = 12, size: int = 16) -> Session:
    rng = np.random.default_rng(0)
    images = rng.integers(0, 256, size=(n, size, size, 3), dtype=np.uint8)
    poses = Poses(utime=np.arange(n, dtype=np.int64) * 200_000,
                  xy=np.stack([np.arange(n, dtype=np.float64), np.zeros(n)], axis=1),
                  yaw=np.zeros(n))
    return Session("s", poses, images, f"rng-{n}-{size}")


@pytest.mark.parametrize("path", ["computed", "cached"])
def test_descriptors_leave_global_rng_untouched(tmp_path, path):
    extractor = ColorHistExtractor(ColorHistConfig(image_size=16))
    session = _session()
    if path == "cached":
        compute_descriptors(extractor, session, tmp_path, batch_size=4, progress=False)
    torch.manual_seed(123)
    np.random.seed(123)
    compute_descriptors(extractor, session, tmp_path, batch_size=4, progress=False)
    after_torch, after_np = torch.rand(3), np.random.rand(3)
    torch.manual_seed(123)
    np.random.seed(123)
    assert torch.equal(after_torch, torch.rand(3)) and np.array_equal(after_np, np.random.rand(3))


def _metrics(stdout: str) -> dict[str, float]:
    block = stdout.split("results:")[-1]
    return {m.group(1): float(m.group(2))
            for m in re.finditer(r"^\s+(\S+/\S+)\s+(\S+)$", block, flags=re.M)}


@pytest.mark.slow
def test_computed_and_cached_descriptors_give_identical_metrics(tmp_path):
    args = [*TINY, "strategy=location_appearance", "trainer.limit_train_batches=0.25",
            "plots.enabled=false", "trainer.num_threads=1"]
    cache = tmp_path / "cache"
    computed = run(args, tmp_path / "out1", cache)
    assert computed.proc.returncode == 0, computed.stderr[-3000:]
    assert "computing efficientnet_lite0 features" in computed.stdout
    cached = run(args, tmp_path / "out2", cache)  # a second process, reading the cache
    assert cached.proc.returncode == 0, cached.stderr[-3000:]
    assert "features of train read from cache" in cached.stdout or "read from cache" in cached.stdout
    first, second = _metrics(computed.stdout), _metrics(cached.stdout)
    assert "test/sr_top5" in first and "test/loss" in first
    assert first == second
