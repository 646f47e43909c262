"""``class_target``: the built-in strategies, loaded from their entry points, run at a target
number of classes on a trajectory with stops, speed changes and revisits."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from omegaconf import OmegaConf
from strategy_helpers import poses

from vpcframe.plugins.registry import get_registry
from vpcframe.stages.partition import partition_training
from vpcframe.strategies.class_target import (
    ClassTargetConfig,
    ClassTargetStrategy,
    Knob,
    search,
    with_class_target,
)


def _drive(n: int = 900, seed: int = 0):
    """A 4-loop drive round a 60 x 40 m block, speed varying 0.3..2 m/s, two long stops;
    features: a smooth function of position (8 looks) plus noise, so appearance follows place."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 0.5
    speed = 1.15 + 0.85 * np.sin(t / 23.0)
    speed[(t > 60) & (t < 90)] = 0.0
    speed[(t > 250) & (t < 270)] = 0.0
    s = np.concatenate([[0.0], np.cumsum(speed[:-1] * 0.5)]) % 200.0
    x = np.clip(s, 0, 60) - np.clip(s - 100, 0, 60)
    y = np.clip(s - 60, 0, 40) - np.clip(s - 160, 0, 40)
    yaw = np.arctan2(np.gradient(y), np.gradient(x) + 1e-9)
    centres = rng.normal(size=(8, 16)).astype(np.float32) * 4
    look = ((x // 20) + 3 * (y // 20)).astype(int) % 8
    features = centres[look] + rng.normal(size=(n, 16)).astype(np.float32)
    return poses(np.column_stack([x, y]), yaw, t), features


def _strategy(name: str, **params):
    return get_registry().create("strategy", OmegaConf.create({"name": name, **params}))


@pytest.mark.parametrize("name,params", [
    ("time", {}), ("location", {}),
    ("time_appearance", {"n_appearance": 4}), ("location_appearance", {"n_appearance": 4}),
    ("grid_heading", {}), ("adaptive_cells", {}), ("appearance_graph", {"pca_dim": None}),
])
@pytest.mark.parametrize("target", [30, 60])
def test_every_builtin_strategy_hits_the_target_within_tolerance(name, params, target):
    p, features = _drive()
    wrapped = with_class_target(_strategy(name, **params), ClassTargetConfig(n_classes=target))
    wrapped.check_inputs(len(p))
    part = partition_training(wrapped, p, features if wrapped.needs_features else None, seed=0)
    assert abs(part.n_classes - target) <= 0.02 * target, (name, part.stats)
    # The value found and the work done are logged with the partition (partition/<key>).
    assert part.stats["class_target_partitions"] <= 12
    knob = wrapped.knob.name
    rerun = _strategy(name, **{**params, knob: type(getattr(wrapped.config, knob))(
        part.stats["class_target_value"])})
    again = rerun.partition(p, features if rerun.needs_features else None, 0)
    np.testing.assert_array_equal(again, part.labels)  # the value found reproduces the labels


def test_time_appearance_needs_a_smaller_K_than_the_target_and_the_search_is_deterministic():
    p, features = _drive()
    runs = []
    for _ in range(2):
        wrapped = ClassTargetStrategy(_strategy("time_appearance", n_appearance=4),
                                      ClassTargetConfig(n_classes=30))
        labels = wrapped.partition(p, features, seed=3)
        runs.append((labels, dict(wrapped.search_stats)))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    assert runs[0][1] == runs[1][1]
    assert runs[0][1]["class_target_value"] < 30  # appearance splits intervals: K < classes


def test_search_memoizes_and_stays_within_max_partitions():
    calls: list[float] = []

    def count(v: float) -> int:  # a staircase: classes = 2 * floor(v / 2)
        calls.append(v)
        return int(2 * (v // 2))

    target = ClassTargetConfig(n_classes=40, tolerance=0.0, max_partitions=6)
    found = search(count, 11.0, Knob("K", True, 1), target, 1000)
    assert len(calls) == len(set(calls)) <= 6  # each value partitioned once
    assert count(found) == 40


def test_a_target_between_two_neighbouring_integers_takes_the_closest_with_a_warning(caplog):
    def count(v: float) -> int:  # only even counts exist
        return int(2 * math.ceil(v / 2))

    target = ClassTargetConfig(n_classes=41, tolerance=0.0)
    with caplog.at_level("WARNING", logger="vpcframe.strategies.class_target"):
        found = search(count, 41.0, Knob("K", True, 1), target, 1000)
    assert count(found) in (40, 42)
    (line,) = [r.getMessage() for r in caplog.records if r.levelname == "WARNING"]
    assert re.fullmatch(r"class_target: n_classes=41 \(± 0%\) lies between two neighbouring "
                        r"values of strategy\.K \(\d+ gives 4[02], \d+ gives 4[02]\); using the "
                        rf"closest, strategy\.K={int(found)} \({count(found)} classes\)", line), line


def test_a_real_valued_knob_whose_count_jumps_over_the_target_stops_at_a_narrow_bracket():
    def count(m: float) -> int:  # 50 classes below M = 2, 40 from there on
        return 50 if m < 2.0 else 40

    target = ClassTargetConfig(n_classes=45, tolerance=0.0, max_partitions=30)
    calls: list[float] = []
    found = search(lambda m: calls.append(m) or count(m), 10.0, Knob("M", False, -1), target, 1000)
    assert abs(found - 2.0) < 0.05 and len(calls) <= 15


def test_a_target_no_value_can_approach_fails_in_one_line_naming_the_closest_value():
    target = ClassTargetConfig(n_classes=41, tolerance=0.0)
    with pytest.raises(ValueError) as err:  # the count saturates at 30
        search(lambda v: int(min(v, 30)), 41.0, Knob("K", True, 1), target, 1000)
    message = str(err.value)
    assert "\n" not in message
    assert message.startswith("class_target.n_classes=41")
    assert "no value left between the closest two" in message
    assert re.search(r"closest strategy\.K=\d+ gives 30 classes$", message), message


def test_a_missed_target_is_logged_with_the_partition():
    p, features = _drive()
    inner = _strategy("time")
    exact = with_class_target(inner, ClassTargetConfig(n_classes=30))
    assert partition_training(exact, p, None, 0).stats["class_target_missed"] == 0.0
    wrapped = with_class_target(_strategy("adaptive_cells"),
                                ClassTargetConfig(n_classes=31, tolerance=0.0))
    part = partition_training(wrapped, p, None, 0)
    assert part.stats["class_target_missed"] == float(part.n_classes != 31)


def test_budget_exhausted_names_the_closest_value():
    target = ClassTargetConfig(n_classes=100, tolerance=0.0, max_partitions=2)
    with pytest.raises(ValueError, match=r"2 partitions computed; closest strategy.M=.* gives \d+ classes"):
        search(lambda v: int(1000 / v**2), 10.0, Knob("M", False, -1), target, 1000)


def test_bad_config_and_target_above_the_images_are_refused_before_any_partition():
    with pytest.raises(ValueError, match="class_target.n_classes must be an integer >= 1"):
        ClassTargetConfig(n_classes=0)
    with pytest.raises(ValueError, match="class_target.tolerance"):
        ClassTargetConfig(n_classes=5, tolerance=1.5)
    with pytest.raises(ValueError, match="class_target.param must name a numeric parameter"):
        ClassTargetStrategy(_strategy("time"), ClassTargetConfig(n_classes=5, param="nope"))
    wrapped = ClassTargetStrategy(_strategy("time"), ClassTargetConfig(n_classes=500))
    with pytest.raises(ValueError, match=r"class_target.n_classes must be <= .* \(100\), got 500"):
        wrapped.check_inputs(100)
    assert with_class_target(_strategy("time"), ClassTargetConfig()).config.name == "time"
    assert not isinstance(with_class_target(_strategy("time"), ClassTargetConfig()),
                          ClassTargetStrategy)
