"""The xy_kmeans example strategy keeps the strategy contract (vpcframe.testing)."""

from __future__ import annotations

import numpy as np
import pytest
from vpcframe_xy_kmeans import XYKMeansStrategy

from vpcframe.testing import check_strategy, create_plugin, make_poses


def test_xy_kmeans_keeps_the_strategy_contract():
    assert check_strategy(XYKMeansStrategy, "xy_kmeans", seeds=(0,), n_images=40, K=4, n_init=1) > 0


def test_standing_still_gives_fewer_classes_than_k():
    strategy = create_plugin("strategy", "xy_kmeans", K=5, n_init=1)
    labels = strategy.partition(make_poses(20, "standing"), None, seed=0)
    assert set(np.unique(labels)) == {0}


def test_bad_k_names_the_key():
    with pytest.raises(ValueError, match=r"strategy.K must be an integer >= 1, got 0"):
        create_plugin("strategy", "xy_kmeans", K=0)
