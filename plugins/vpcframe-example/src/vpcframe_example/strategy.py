"""``course_sectors``: K equal intervals of travelled distance × ``n_headings`` compass sectors."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vpcframe.api import (
    PLUGIN_API_VERSION,
    Poses,
    Strategy,
    StrategyConfig,
    check_int,
    cue_values,
    equal_intervals,
    group_labels,
    heading_bins,
    require_at_most_images,
)


@dataclass
class CourseSectorsConfig(StrategyConfig):
    """``K``: intervals of travelled distance (>= 1); ``n_headings``: equal compass sectors
    (1..36) of the heading. A class is one (interval, sector) pair that has images, so there
    are at most ``K * n_headings`` classes."""

    K: int = 10
    n_headings: int = 4

    def __post_init__(self) -> None:
        check_int("strategy.K", self.K, 1)
        check_int("strategy.n_headings", self.n_headings, 1, 36)


class CourseSectorsStrategy(Strategy):
    """Labels = (travel interval, heading sector) pairs, numbered by first appearance."""

    config_class = CourseSectorsConfig
    needs_features = False
    plugin_api_version = PLUGIN_API_VERSION

    def check_inputs(self, n_images: int) -> None:
        require_at_most_images("K", self.config.K, n_images)

    def partition(self, poses: Poses, features: np.ndarray | None, seed: int) -> np.ndarray:
        where = equal_intervals(cue_values(poses, "location"), self.config.K)
        sector = heading_bins(poses.yaw, 360.0 / self.config.n_headings)
        return group_labels(where, sector)
