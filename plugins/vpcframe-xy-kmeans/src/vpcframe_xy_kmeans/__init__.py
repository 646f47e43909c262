"""Example vpcframe strategy plugin: k-means on the (x, y) training positions."""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from vpcframe.api import (
    PLUGIN_API_VERSION,
    Poses,
    Strategy,
    StrategyConfig,
    check_int,
    relabel_first_appearance,
    require_at_most_images,
)


@dataclass
class XYKMeansConfig(StrategyConfig):
    """``K``: requested number of classes (>= 1); ``n_init``: k-means restarts (>= 1)."""

    K: int = 50
    n_init: int = 3

    def __post_init__(self) -> None:
        check_int("strategy.K", self.K, 1)
        check_int("strategy.n_init", self.n_init, 1)


class XYKMeansStrategy(Strategy):
    """Classes are the k-means clusters of the training positions (heading ignored).

    With fewer than ``K`` distinct positions (a robot that only stood still) there are fewer
    than ``K`` classes; labels stay contiguous.
    """

    config_class = XYKMeansConfig
    needs_features = False
    plugin_api_version = PLUGIN_API_VERSION

    def check_inputs(self, n_images: int) -> None:
        require_at_most_images("K", self.config.K, n_images)

    def partition(self, poses: Poses, features: np.ndarray | None, seed: int) -> np.ndarray:
        # scikit-learn is imported here, where it is used: listing plugins or composing a
        # config imports this module and must stay fast.
        from sklearn.cluster import KMeans
        from sklearn.exceptions import ConvergenceWarning

        km = KMeans(n_clusters=self.config.K, n_init=self.config.n_init, random_state=seed)
        with warnings.catch_warnings():
            # Fewer distinct positions than K: fine, see the class docstring.
            warnings.simplefilter("ignore", ConvergenceWarning)
            raw = km.fit_predict(poses.xy)
        # Contiguous labels in order of first appearance along the route.
        return relabel_first_appearance(raw)
