"""Each pipeline stage on its own, with real plugins loaded from entry points."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from vpcframe.config.schema import GroundTruthConfig
from vpcframe.plugins.contracts import Dataset, DatasetConfig
from vpcframe.plugins.registry import get_registry
from vpcframe.stages.labelling import label_test_images, match_test_images
from vpcframe.stages.partition import partition_training
from vpcframe.stages.sessions import load_sessions
from vpcframe.types import Poses, Session, SessionPair


def straight_session(name: str, n: int, step_m: float = 1.0, yaw: float = 0.0) -> Session:
    utime = np.arange(n, dtype=np.int64) * 200_000
    xy = np.stack([np.arange(n) * step_m, np.zeros(n)], axis=1)
    images = np.zeros((n, 16, 16, 3), np.uint8)
    images[:, :, :, 0] = (np.arange(n) * 7 % 256)[:, None, None]
    return Session(name, Poses(utime, xy, np.full(n, yaw)), images, fingerprint=f"{name}-{n}")


class PairDataset(Dataset):
    def __init__(self, pair: SessionPair):
        super().__init__(DatasetConfig(name="pair"))
        self.pair = pair
        self.calls: list[tuple[int, Path]] = []

    def load(self, image_size, cache_dir):
        self.calls.append((image_size, cache_dir))
        return self.pair


def test_load_sessions_passes_size_and_cache_and_rejects_empty(tmp_path):
    pair = SessionPair(straight_session("a", 10), straight_session("b", 5))
    dataset = PairDataset(pair)
    assert load_sessions(dataset, 64, tmp_path) is pair
    assert dataset.calls == [(64, tmp_path)]
    empty = PairDataset(SessionPair(straight_session("a", 10), straight_session("b", 0)))
    with pytest.raises(ValueError, match="test session 'b' has no images"):
        load_sessions(empty, 64, tmp_path)


def test_partition_stage_reports_sizes_and_stats():
    strategy = get_registry().create("strategy", {"name": "location", "K": 4})
    partition = partition_training(strategy, straight_session("s", 20).poses, None, seed=0)
    assert partition.labels.shape == (20,) and partition.n_classes == 4
    assert partition.class_sizes.sum() == 20
    assert partition.stats["n_classes"] == 4


def test_ground_truth_stage_labels_through_the_partition():
    train = straight_session("train", 30).poses  # x = 0..29 m, heading 0
    test = Poses(np.array([0, 1, 2], dtype=np.int64),
                 np.array([[5.2, 0.0], [100.0, 0.0], [10.0, 0.0]]), np.array([0.0, 0.0, np.pi]))
    gt = GroundTruthConfig()
    match = match_test_images(train, test, gt)
    assert match.tolist() == [5, -1, -1]  # too far; opposite heading
    labels = np.repeat(np.arange(3), 10)
    truth = label_test_images(match, labels)
    assert truth.labels.tolist() == [0, -1, -1]
    assert (truth.n_valid, truth.n_invalid) == (1, 2)
    with pytest.raises(ValueError, match="gt.max_heading_deg"):
        GroundTruthConfig(max_heading_deg=200)


def test_load_run_fails_fast_on_missing_weights_and_bad_sections(tmp_path):
    from hydra import compose, initialize_config_module

    from vpcframe.config.run import load_run as build_parts
    from vpcframe.config.store import register_configs

    register_configs(get_registry())

    def parts(overrides):
        with initialize_config_module(version_base="1.3", config_module="vpcframe.conf"):
            return build_parts(compose(config_name="config", overrides=overrides))

    missing = tmp_path / "absent.pth"
    with pytest.raises(Exception, match="absent.pth"):
        parts(["extractor=alexnet", "extractor.weights=path", f"extractor.weights_path={missing}"])
    with pytest.raises(ValueError, match="model.optimizer"):
        parts(["extractor=colorhist", "model.optimizer=lbfgs"])
    for override, key in [("trainer.max_epochs=0", "trainer.max_epochs"),
                          ("trainer.num_threads=0", "trainer.num_threads"),
                          ("trainer.limit_train_batches=1.5", "trainer.limit_train_batches"),
                          ("data.batch_size=0", "data.batch_size"),
                          ("data.val_fraction=1.0", "data.val_fraction"),
                          ("data.num_workers=-1", "data.num_workers"),
                          ("model.momentum=1.5", "model.momentum"),
                          ("gt.max_distance_m=0", "gt.max_distance_m")]:
        with pytest.raises(ValueError, match=rf"^{re.escape(key)} must be"):
            parts(["extractor=colorhist", override])
    ok = parts(["extractor=colorhist", "strategy=time", "strategy.K=7"])
    assert ok.strategy.config.K == 7 and set(ok.metrics) == {"sr", "nsr", "loss", "counts", "localization"}
