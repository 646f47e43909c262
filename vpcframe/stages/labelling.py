"""Stage 4: ground-truth classes of the test images under a given partition."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vpcframe.config.schema import GroundTruthConfig
from vpcframe.groundtruth import ground_truth_labels, match_to_training
from vpcframe.types import Poses


@dataclass(frozen=True)
class TestGroundTruth:
    """``match``: ``(M,)`` training-image index per test image or −1; ``labels``: ``(M,)``
    ground-truth class or −1 (invalid)."""

    match: np.ndarray
    labels: np.ndarray

    @property
    def n_valid(self) -> int:
        return int((self.labels >= 0).sum())

    @property
    def n_invalid(self) -> int:
        return int((self.labels < 0).sum())


def match_test_images(train: Poses, test: Poses, gt: GroundTruthConfig) -> np.ndarray:
    """The partition-independent part: nearest admissible training image of each test image."""
    return match_to_training(train, test, max_heading_deg=gt.max_heading_deg,
                             max_distance_m=gt.max_distance_m)


def label_test_images(match: np.ndarray, train_labels: np.ndarray) -> TestGroundTruth:
    return TestGroundTruth(match=match, labels=ground_truth_labels(match, train_labels))
