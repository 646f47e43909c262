"""Helper of test_cache.py, imported by spawned processes: a slow extractor that records every
descriptor computation in a counter file."""

from __future__ import annotations

import os
import time

import numpy as np

from vpcframe.extractors.colorhist import ColorHistConfig, ColorHistExtractor
from vpcframe.features.cache import compute_descriptors
from vpcframe.types import Poses, Session


class CountingColorHist(ColorHistExtractor):
    """ColorHist whose descriptor-model builds are appended to ``counter_path`` (one line
    per computation) and whose forward passes take ``delay`` seconds each."""

    def __init__(self, config: ColorHistConfig, counter_path: str, delay: float = 0.0) -> None:
        super().__init__(config)
        self.counter_path, self.delay = counter_path, delay

    def build_descriptor_model(self):
        with open(self.counter_path, "a") as f:
            f.write(f"{os.getpid()}\n")
        model = super().build_descriptor_model()
        if self.delay:
            model.register_forward_hook(lambda *args: time.sleep(self.delay))
        return model


def shared_session() -> Session:
    rng = np.random.default_rng(42)
    images = rng.integers(0, 256, (8, 16, 16, 3), dtype=np.uint8)
    poses = Poses(np.arange(8, dtype=np.int64), np.zeros((8, 2)), np.zeros(8))
    return Session("parallel", poses, images, "parallel-session-v1")


def worker(cache_dir: str, counter_path: str, out_path: str, barrier) -> None:
    extractor = CountingColorHist(ColorHistConfig(image_size=16), counter_path, delay=0.3)
    session = shared_session()
    barrier.wait(timeout=120)  # both processes ask at the same moment
    features = compute_descriptors(extractor, session, cache_dir, batch_size=4, progress=False)
    np.save(out_path, features)
