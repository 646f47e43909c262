"""Stage 3: partition the training session into place classes, and check the result."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from vpcframe.plugins.contracts import Strategy
from vpcframe.strategies.stats import partition_stats
from vpcframe.types import Poses, Session


@dataclass(frozen=True)
class Partition:
    """Labels of the training images.

    Attributes:
        labels: ``(N,)`` int64, contiguous ``0..n_classes-1``.
        class_sizes: ``(n_classes,)`` int64 images per class.
        stats: ``n_classes``, ``size_min``, ``size_median``, ``size_max``.
    """

    labels: np.ndarray
    class_sizes: np.ndarray
    stats: dict[str, float]

    @property
    def n_classes(self) -> int:
        return len(self.class_sizes)


def check_labels(labels: np.ndarray, n_images: int, strategy_name: str) -> np.ndarray:
    """Enforce the strategy contract; return the labels as int64."""
    labels = np.asarray(labels)
    if labels.shape != (n_images,):
        raise RuntimeError(f"strategy {strategy_name!r} returned labels of shape {labels.shape}, "
                           f"expected ({n_images},)")
    if not np.issubdtype(labels.dtype, np.integer):
        raise RuntimeError(f"strategy {strategy_name!r} returned {labels.dtype} labels, expected integers")
    labels = labels.astype(np.int64)
    present = np.unique(labels)
    if n_images and (present[0] != 0 or present[-1] != len(present) - 1):
        raise RuntimeError(f"strategy {strategy_name!r} returned labels that are not contiguous "
                           f"from 0 (min {present[0]}, max {present[-1]}, {len(present)} distinct)")
    return labels


def partition_training(strategy: Strategy, poses: Poses, features: np.ndarray | None,
                       seed: int) -> Partition:
    labels = check_labels(strategy.partition(poses, features, seed), len(poses),
                          strategy.config.name)
    sizes = np.bincount(labels).astype(np.int64)
    return Partition(labels=labels, class_sizes=sizes, stats=partition_stats(labels))


def partition_table(session: Session, labels: np.ndarray) -> pd.DataFrame:
    """One row per training image: ``utime, x, y, yaw, label`` (the ``partition.csv`` artifact)."""
    p = session.poses
    return pd.DataFrame({"utime": p.utime, "x": p.xy[:, 0], "y": p.xy[:, 1], "yaw": p.yaw,
                         "label": labels})


def write_partition_csv(session: Session, labels: np.ndarray, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    partition_table(session, labels).to_csv(path, index=False)
    return path
