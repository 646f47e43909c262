"""Stage 3: partition the training session into place classes, and check the result."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from vpcframe.plugins.calls import plugin_call
from vpcframe.plugins.contracts import Strategy, check_labels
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


def partition_training(strategy: Strategy, poses: Poses, features: np.ndarray | None,
                       seed: int) -> Partition:
    """Run ``strategy`` on the training poses (and features) and check its labels.

    Raises:
        PluginCallError: the strategy raised (wrapped, naming the plugin and its distribution).
        RuntimeError: if the strategy breaks the label contract (:func:`check_labels`).
    """
    with plugin_call(strategy, "partition(poses, features, seed)"):
        raw = strategy.partition(poses, features, seed)
    labels = check_labels(raw, len(poses), strategy.config.name)
    sizes = np.bincount(labels).astype(np.int64)
    stats = partition_stats(labels)
    stats.update(getattr(strategy, "search_stats", {}))  # class_target's value found (#26)
    return Partition(labels=labels, class_sizes=sizes, stats=stats)


def partition_table(session: Session, labels: np.ndarray) -> pd.DataFrame:
    """One row per training image: ``utime, x, y, yaw, label`` (the ``partition.csv`` artifact)."""
    p = session.poses
    return pd.DataFrame({"utime": p.utime, "x": p.xy[:, 0], "y": p.xy[:, 1], "yaw": p.yaw,
                         "label": labels})


def write_partition_csv(session: Session, labels: np.ndarray, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    partition_table(session, labels).to_csv(path, index=False)
    return path
