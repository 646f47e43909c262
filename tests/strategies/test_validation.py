"""Invalid parameters are rejected up front, with the parameter named."""

from __future__ import annotations

import numpy as np
import pytest
from strategy_helpers import along_x

from vpcframe.plugins.registry import get_registry
from vpcframe.strategies.adaptive_cells import AdaptiveCellsConfig
from vpcframe.strategies.appearance_graph import AppearanceGraphConfig
from vpcframe.strategies.appearance_interval import AppearanceIntervalConfig
from vpcframe.strategies.grid_heading import GridHeadingConfig
from vpcframe.strategies.interval import IntervalConfig, TimeStrategy

APPEARANCE = ("time_appearance", "location_appearance")
K_STRATEGIES = ("time", "location", *APPEARANCE, "appearance_graph")

INVALID = [
    *[(name, {"K": value}) for name in K_STRATEGIES for value in (0, -3)],
    *[(name, {"n_appearance": 0}) for name in APPEARANCE],
    *[(name, {"min_class_size": 0}) for name in APPEARANCE],
    *[(name, {"pca_dim": 0}) for name in (*APPEARANCE, "appearance_graph")],
    *[(name, {"kmeans": "elkan"}) for name in APPEARANCE],
    *[(name, {"n_init": 0}) for name in APPEARANCE],
    *[(name, {"max_iter": 0}) for name in APPEARANCE],
    *[(name, {"minibatch_above": 0}) for name in APPEARANCE],
    ("grid_heading", {"M": 0.0}),
    ("grid_heading", {"M": -10.0}),
    ("grid_heading", {"M": float("inf")}),
    ("grid_heading", {"alpha": 0.0}),
    ("grid_heading", {"alpha": 360.5}),
    ("grid_heading", {"alpha": -30.0}),
    ("grid_heading", {"min_images": 0}),
    ("grid_heading", {"small_classes": "keep"}),
    ("adaptive_cells", {"img_max": 0}),
    ("adaptive_cells", {"img_min": 0}),
    ("adaptive_cells", {"heading_bins": 0}),
    ("adaptive_cells", {"min_cell_m": 0.0}),
    ("adaptive_cells", {"small_classes": "ignore"}),
    ("adaptive_cells", {"sector_cost_m": -1.0}),
    ("appearance_graph", {"n_neighbors": 0}),
    ("appearance_graph", {"linkage": "single"}),
    ("appearance_graph", {"max_segments": 1}),
    ("appearance_graph", {"heading_scale_m": -1.0}),
]


@pytest.mark.parametrize(("name", "params"), INVALID, ids=lambda v: str(v))
def test_invalid_parameter_is_named_through_the_registry(name, params):
    (key,) = params
    with pytest.raises(ValueError, match=rf"strategy\.{key}\b"):
        get_registry().create("strategy", {"name": name, **params})


def test_img_min_above_img_max_names_both():
    with pytest.raises(ValueError, match=r"strategy\.img_min must be <= strategy\.img_max"):
        AdaptiveCellsConfig(img_max=5, img_min=6)


@pytest.mark.parametrize("config_class", [IntervalConfig, AppearanceIntervalConfig, AppearanceGraphConfig])
@pytest.mark.parametrize("value", [2.5, True, "10", None])
def test_non_integer_k_is_rejected(config_class, value):
    with pytest.raises(ValueError, match=r"strategy\.K must be an integer >= 1"):
        config_class(K=value)


def test_non_integer_k_from_the_command_line_is_rejected():
    with pytest.raises(ValueError, match="K"):  # OmegaConf's ValidationError is a ValueError
        get_registry().create("strategy", {"name": "time", "K": 2.5})


@pytest.mark.parametrize("value", [True, "30", None, float("nan")])
def test_non_numeric_alpha_is_rejected(value):
    with pytest.raises(ValueError, match=r"strategy\.alpha must be a finite number in \(0, 360\]"):
        GridHeadingConfig(alpha=value)


@pytest.mark.parametrize("name", K_STRATEGIES)
def test_k_above_the_number_of_images_is_rejected_by_check_inputs(name):
    strategy = get_registry().create("strategy", {"name": name, "K": 11})
    strategy.check_inputs(11)
    with pytest.raises(ValueError,
                       match=r"strategy\.K must be <= the number of training images \(10\), got 11"):
        strategy.check_inputs(10)


@pytest.mark.parametrize("name", APPEARANCE)
def test_n_appearance_above_the_number_of_images_is_rejected(name):
    strategy = get_registry().create("strategy", {"name": name, "K": 2, "n_appearance": 8})
    with pytest.raises(ValueError, match=r"strategy\.n_appearance must be <= the number"):
        strategy.check_inputs(7)


def test_img_min_above_the_number_of_images_is_rejected():
    strategy = get_registry().create("strategy", {"name": "adaptive_cells", "img_min": 5})
    with pytest.raises(ValueError, match=r"strategy\.img_min must be <= the number"):
        strategy.check_inputs(4)


def test_partition_checks_the_session():
    strategy = TimeStrategy(IntervalConfig(K=5))
    with pytest.raises(ValueError, match="at least one training image"):
        strategy.partition(along_x([]), None, 0)


def test_a_strategy_takes_its_config_as_validated_on_construction():
    with pytest.raises(ValueError, match=r"^strategy\.K must be an integer >= 1, got 0$"):
        TimeStrategy(IntervalConfig(K=0))
    with pytest.raises(TypeError, match="TimeStrategy needs a IntervalConfig"):
        TimeStrategy(AdaptiveCellsConfig())


COUNTS = {"time": ("K",), "location": ("K",), "time_appearance": ("K", "n_appearance"),
          "location_appearance": ("K", "n_appearance"), "appearance_graph": ("K",),
          "adaptive_cells": ("img_min",), "grid_heading": ()}


def test_counts_cover_every_built_in_strategy():
    registry = get_registry()
    built_in = {name for name in registry.names("strategy")
                if registry.distribution("strategy", name).startswith("vpcframe==")}
    assert built_in == set(COUNTS)


@pytest.mark.parametrize("name", sorted(COUNTS))
def test_every_count_is_checked_by_the_one_shared_rule_once(name, monkeypatch):
    """check_inputs of every built-in strategy goes through require_at_most_images (the public
    helper of vpcframe.api), and partition does not check again (the pipeline calls
    check_inputs once, before features)."""
    from vpcframe import api
    from vpcframe.strategies import base

    assert api.require_at_most_images is base.require_at_most_images
    calls = []
    monkeypatch.setattr(base, "require_at_most_images",
                        lambda count, value, n: calls.append((count, value, n)))
    strategy = get_registry().create("strategy", {"name": name})
    strategy.check_inputs(300)
    assert calls == [(count, getattr(strategy.config, count), 300) for count in COUNTS[name]]
    calls.clear()
    features = np.random.default_rng(0).normal(size=(300, 8)).astype(np.float32)
    strategy.partition(along_x(np.arange(0, 300, 1.0)), features if strategy.needs_features else None, 0)
    assert calls == []


@pytest.mark.parametrize("name", K_STRATEGIES)
def test_k_has_one_message_for_each_bound(name):
    registry = get_registry()
    with pytest.raises(ValueError) as low:
        registry.create("strategy", {"name": name, "K": 0})
    assert str(low.value) == "strategy.K must be an integer >= 1, got 0"
    with pytest.raises(ValueError) as high:
        registry.create("strategy", {"name": name, "K": 30, "n_appearance": 2}
                        if name in APPEARANCE else {"name": name, "K": 30}).check_inputs(20)
    assert str(high.value) == "strategy.K must be <= the number of training images (20), got 30"


def test_defaults_are_valid_and_partition_a_small_world():
    p = along_x(np.arange(0, 300, 1.0))
    f = np.random.default_rng(0).normal(size=(300, 8)).astype(np.float32)
    registry = get_registry()
    for name in ("time", "location", *APPEARANCE, "grid_heading", "adaptive_cells", "appearance_graph"):
        strategy = registry.create("strategy", {"name": name})
        strategy.check_inputs(300)
        labels = strategy.partition(p, f if strategy.needs_features else None, 0)
        assert labels.max() + 1 >= 2, name
