"""``grid_heading``: CosPlace-style classes, a square cell of M metres × a heading sector of α°.

Cells are anchored at the coordinate origin, ``(floor(x / M), floor(y / M))`` like CosPlace's
UTM cells, so the grid does not move when images are added and a revisit of the same place in
the same direction falls into the same class whatever the time. Heading sectors are
``[b·α, (b+1)·α)`` degrees of the yaw taken in [0°, 360°); when α does not divide 360 the last
sector is narrower. Classes with fewer than ``min_images`` images are absorbed according to
``small_classes`` (see :mod:`vpcframe.strategies.small_classes`): CosPlace drops them from
training, but the strategy contract labels every image, so ``drop`` hands each of their images
to the class of the nearest kept image and ``merge`` moves the whole small class to the nearest
kept class (centroid to centroid), where one heading sector of difference costs as much as one
cell side M. The number of classes is data-dependent.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from vpcframe.plugins.contracts import StrategyConfig
from vpcframe.strategies.base import PartitionStrategy, key
from vpcframe.strategies.headings import heading_bins
from vpcframe.strategies.labels import group_labels
from vpcframe.strategies.small_classes import SMALL_CLASS_MODES, absorb_small_classes, pose_points
from vpcframe.types import Poses
from vpcframe.validation import check_choice, check_int, check_real

log = logging.getLogger(__name__)


@dataclass
class GridHeadingConfig(StrategyConfig):
    """Config of ``grid_heading``.

    Attributes:
        M: cell side in metres (> 0). CosPlace: 10.
        alpha: heading sector width in degrees, in (0, 360]; 360 ignores heading. CosPlace: 30.
        min_images: classes with fewer images are absorbed (integer >= 1). CosPlace uses 10;
            the default 2 only absorbs singletons, so small synthetic worlds keep their classes.
        small_classes: ``merge`` (whole class into the nearest kept class) or ``drop`` (each
            image into the class of its nearest kept image); one heading sector of difference
            counts as M metres.
    """

    M: float = 10.0
    alpha: float = 30.0
    min_images: int = 2
    small_classes: str = "merge"
    #: ``class_target`` searches the cell side; larger cells, fewer classes.
    class_count_knob: ClassVar[tuple[str, int]] = ("M", -1)

    def __post_init__(self) -> None:
        check_real(key("M"), self.M, 0.0, low_open=True)
        check_real(key("alpha"), self.alpha, 0.0, 360.0, low_open=True)
        check_int(key("min_images"), self.min_images, 1)
        check_choice(key("small_classes"), self.small_classes, SMALL_CLASS_MODES)


def grid_cells(xy: np.ndarray, side_m: float) -> np.ndarray:
    """``(N, 2)`` int64 cell of each ``(N, 2)`` position: ``floor(x / side), floor(y / side)``."""
    return np.floor(np.asarray(xy, dtype=np.float64) / side_m).astype(np.int64)


class GridHeadingStrategy(PartitionStrategy):
    """Classes are (M-metre cell, α-degree heading sector) pairs; small ones absorbed."""

    config_class: ClassVar[type[GridHeadingConfig]] = GridHeadingConfig
    needs_features: ClassVar[bool] = False

    def _labels(self, poses: Poses, features: np.ndarray | None, seed: int) -> np.ndarray:
        cfg: GridHeadingConfig = self.config
        cells = grid_cells(poses.xy, cfg.M)
        bins = heading_bins(poses.yaw, cfg.alpha)
        labels = group_labels(cells[:, 0], cells[:, 1], bins)
        points = pose_points(poses.xy, poses.yaw, sector_cost_m=cfg.M, alpha_deg=cfg.alpha)
        labels = absorb_small_classes(labels, points, cfg.min_images, cfg.small_classes, "min_images")
        log.info("grid_heading: %d classes (M=%g m, alpha=%g deg)", labels.max() + 1, cfg.M, cfg.alpha)
        return labels
