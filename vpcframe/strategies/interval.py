"""The paper's ``time`` and ``location`` strategies: K equal intervals of one cue.

``time`` cuts the span between the first and last timestamp into K intervals of equal duration;
``location`` does the same over cumulative travel distance. A class is the set of images in one
interval; empty intervals produce no class, so a stop (time passes, distance does not) costs
``time`` classes and ``location`` none. Labels are numbered in time order.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from vpcframe.strategies.base import CountConfig, PartitionStrategy
from vpcframe.strategies.cues import cue_values, equal_intervals
from vpcframe.strategies.labels import relabel_first_appearance
from vpcframe.types import Poses


@dataclass
class IntervalConfig(CountConfig):
    """Config of ``time`` and ``location``.

    Attributes:
        K: number of equal intervals (integer >= 1, at most the number of images); the number
            of classes is K minus the number of empty intervals.
    """


class _IntervalStrategy(PartitionStrategy):
    """K equal intervals of :attr:`cue`; one class per non-empty interval."""

    config_class: ClassVar[type[IntervalConfig]] = IntervalConfig
    needs_features: ClassVar[bool] = False
    cue: ClassVar[str] = ""

    def _labels(self, poses: Poses, features: np.ndarray | None, seed: int) -> np.ndarray:
        index = equal_intervals(cue_values(poses, self.cue), self.config.K)
        return relabel_first_appearance(index)


class TimeStrategy(_IntervalStrategy):
    """``time``: K intervals of equal duration between the first and last timestamp."""

    cue = "time"


class LocationStrategy(_IntervalStrategy):
    """``location``: K intervals of equal cumulative travel distance along the trajectory."""

    cue = "location"
