"""``adaptive_cells``: PlaNet-style adaptive square cells, optionally split by heading.

The bounding square of the training positions is split into four, recursively, while a cell
holds more than ``img_max`` images (and its quadrants would be at least ``min_cell_m`` wide).
With ``heading_bins`` > 1 the images are first divided into that many equal heading sectors and
each sector gets its own tree over the same root square (so every class respects ``img_max``
and cells of different sectors align). Leaves with fewer than ``img_min`` images are absorbed
as in ``grid_heading`` (``small_classes``: ``merge`` or ``drop``; PlaNet drops them from
training, but every image keeps a label; a heading sector of difference costs
``sector_cost_m``). The number of classes is data-dependent.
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
from vpcframe.strategies.quadtree import bounding_square, quadtree_leaves
from vpcframe.strategies.small_classes import SMALL_CLASS_MODES, absorb_small_classes, pose_points
from vpcframe.types import Poses
from vpcframe.validation import check_choice, check_int, check_real

log = logging.getLogger(__name__)


@dataclass
class AdaptiveCellsConfig(StrategyConfig):
    """Config of ``adaptive_cells``.

    Attributes:
        img_max: a cell with more images is split into four (integer >= 1).
        img_min: cells with fewer images are absorbed (integer >= 1, <= img_max).
        heading_bins: number of equal heading sectors, each with its own tree (integer >= 1;
            1 ignores heading).
        min_cell_m: cells are never split below this side in metres (> 0).
        small_classes: ``merge`` or ``drop``, as in ``grid_heading``.
        sector_cost_m: when absorbing small classes, one heading sector of difference counts
            as this many metres (>= 0; unused with ``heading_bins`` = 1).
    """

    img_max: int = 50
    img_min: int = 5
    heading_bins: int = 1
    min_cell_m: float = 1.0
    small_classes: str = "merge"
    sector_cost_m: float = 10.0
    #: Count fields that must not exceed the number of training images.
    at_most_images: ClassVar[tuple[str, ...]] = ("img_min",)
    #: ``class_target`` searches the split threshold; a larger one, fewer classes.
    class_count_knob: ClassVar[tuple[str, int]] = ("img_max", -1)

    def __post_init__(self) -> None:
        check_int(key("img_max"), self.img_max, 1)
        check_int(key("img_min"), self.img_min, 1)
        if self.img_min > self.img_max:
            raise ValueError(
                f"{key('img_min')} must be <= {key('img_max')} ({self.img_max}), got {self.img_min}"
            )
        check_int(key("heading_bins"), self.heading_bins, 1)
        check_real(key("min_cell_m"), self.min_cell_m, 0.0, low_open=True)
        check_choice(key("small_classes"), self.small_classes, SMALL_CLASS_MODES)
        check_real(key("sector_cost_m"), self.sector_cost_m, 0.0)


class AdaptiveCellsStrategy(PartitionStrategy):
    """Quadtree leaves (per heading sector) with at most ``img_max`` images; small ones absorbed."""

    config_class: ClassVar[type[AdaptiveCellsConfig]] = AdaptiveCellsConfig
    needs_features: ClassVar[bool] = False

    def _labels(self, poses: Poses, features: np.ndarray | None, seed: int) -> np.ndarray:
        cfg: AdaptiveCellsConfig = self.config
        root = bounding_square(poses.xy)
        bins = heading_bins(poses.yaw, 360.0 / cfg.heading_bins)
        leaves = np.empty(len(poses), dtype=np.int64)
        for b in np.unique(bins):
            members = np.flatnonzero(bins == b)
            leaves[members] = quadtree_leaves(poses.xy[members], root, cfg.img_max, cfg.min_cell_m)
        labels = group_labels(bins, leaves)
        points = pose_points(poses.xy, poses.yaw, cfg.sector_cost_m, 360.0 / cfg.heading_bins)
        labels = absorb_small_classes(labels, points, cfg.img_min, cfg.small_classes, "img_min")
        log.info("adaptive_cells: %d classes (img_max=%d, img_min=%d)", labels.max() + 1,
                 cfg.img_max, cfg.img_min)
        return labels
