"""The partition map: the training trajectory coloured by place class (the paper's Fig. C).

East (y) runs to the right and north (x) up, in equal metres. Classes are numbered in time
order, so neighbouring places have consecutive labels; colours are spread around the hue circle
by the golden ratio (with alternating saturation/brightness), which gives consecutive labels
clearly different colours and repeats no colour for hundreds of classes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.colors import hsv_to_rgb

from vpcframe.plots.figure import TRAIN_TRACK, map_axes, message, new_figure, save
from vpcframe.types import Poses

_GOLDEN = (np.sqrt(5.0) - 1.0) / 2.0
#: Classes are numbered on the map when there are at most this many.
MAX_ANNOTATED_CLASSES = 40


def class_colors(n_classes: int) -> np.ndarray:
    """``(n_classes, 3)`` RGB in [0, 1]: a qualitative palette where label i and i+1 differ."""
    i = np.arange(n_classes, dtype=np.float64)
    hue = np.mod(i * _GOLDEN, 1.0)
    saturation = np.where(np.arange(n_classes) % 2 == 0, 0.85, 0.6)
    value = np.array([0.92, 0.72, 0.82])[np.arange(n_classes) % 3]
    return hsv_to_rgb(np.column_stack([hue, saturation, value]))


def plot_partition_map(poses: Poses, labels: np.ndarray, path: Path, title: str = "") -> Path:
    """Draw the training trajectory coloured by class and save it as a PNG.

    Args:
        poses: the training poses (N images; ``xy`` in metres, x north, y east).
        labels: ``(N,)`` integer class of each image, contiguous ``0..C-1``.
        path: where to write the PNG (parent folders are created).
        title: shown above the map, followed by the number of classes.

    Returns:
        ``path`` as a :class:`~pathlib.Path`.
    """
    labels = np.asarray(labels)
    if labels.shape != (len(poses),):
        raise ValueError(f"labels must have shape ({len(poses)},), got {labels.shape}")
    fig = new_figure(7.0, 7.0)
    ax = fig.add_subplot(1, 1, 1)
    if len(poses) == 0:
        message(ax, "no training images")
        return save(fig, Path(path))
    labels = labels.astype(np.int64)
    n_classes = int(labels.max()) + 1
    x, y = poses.xy[:, 0], poses.xy[:, 1]
    ax.plot(y, x, color=TRAIN_TRACK, linewidth=0.6, zorder=1)
    marker_size = float(np.clip(4000.0 / len(poses), 1.0, 16.0))
    ax.scatter(y, x, c=class_colors(n_classes)[labels], s=marker_size, linewidths=0, zorder=2)
    if n_classes <= MAX_ANNOTATED_CLASSES:
        _annotate_classes(ax, poses.xy, labels, n_classes)
    map_axes(ax)
    heading = f"{title} — " if title else ""
    ax.set_title(f"{heading}{n_classes} classes, {len(poses)} images")
    return save(fig, Path(path))


def _annotate_classes(ax, xy: np.ndarray, labels: np.ndarray, n_classes: int) -> None:
    """Write each class number at its medoid-like image (the member nearest its centroid)."""
    for c in range(n_classes):
        members = xy[labels == c]
        if len(members) == 0:
            continue
        centre = members[np.argmin(np.linalg.norm(members - members.mean(axis=0), axis=1))]
        ax.annotate(str(c), (centre[1], centre[0]), fontsize=7, ha="center", va="center",
                    zorder=3, bbox={"boxstyle": "round,pad=0.15", "fc": "white", "alpha": 0.6,
                                    "lw": 0})
