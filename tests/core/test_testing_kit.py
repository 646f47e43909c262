"""vpcframe.testing: the built-in plugins pass the contract checks; broken plugins fail them
with messages that say what broke."""

from __future__ import annotations

import subprocess
from dataclasses import dataclass

import numpy as np
import pytest

from vpcframe.api import Metric, MetricConfig, Strategy, StrategyConfig
from vpcframe.plugins.registry import get_registry
from vpcframe.testing import (
    TRAJECTORIES,
    check_extractor,
    check_metric,
    check_strategy,
    console_script,
    make_eval_context,
    make_poses,
    make_session,
    parameter_variants,
)

STRATEGIES = {
    "time": {"K": 6}, "location": {"K": 6},
    "time_appearance": {"K": 3, "n_appearance": 2}, "location_appearance": {"K": 3, "n_appearance": 2},
    "grid_heading": {"M": 10.0}, "adaptive_cells": {"img_max": 20, "img_min": 3},
    "appearance_graph": {"K": 4, "n_neighbors": 4, "pca_dim": 4},
}
#: Inputs a built-in refuses in partition (data-dependent: grid_heading's min_images needs the cells).
REFUSES = {"grid_heading": ("single", "pair")}


def test_fixtures_cover_stops_reversals_and_single_images():
    assert len(make_poses(kind="single")) == 1 and len(make_poses(kind="pair")) == 2
    stops = make_poses(60, "stops")
    assert (np.diff(stops.travelled_distance()) < 0.2).sum() >= 6  # standing still, time running
    steps = np.linalg.norm(np.diff(stops.xy, axis=0), axis=1)
    assert steps.max() < 1.5 + 0.5, f"a {steps.max():.1f} m jump: the robot teleports after a stop"
    assert np.allclose(stops.travelled_distance()[-1], make_poses(60 - 18, "loop").travelled_distance()[-1],
                       rtol=0.1)  # it drives the whole loop, only later
    assert np.all(np.diff(stops.utime) > 0)
    back = make_poses(40, "reversal")
    assert set(np.round(back.yaw, 6)) == {0.0, round(np.pi, 6)}
    assert make_poses(30, "standing").travelled_distance()[-1] == 0
    session = make_session(12, image_size=8)
    assert session.images.shape == (12, 8, 8, 3) and session.images.dtype == np.uint8
    ctx = make_eval_context(n_classes=4)
    assert ctx.logits.shape[1] == 4 and 0 < ctx.valid.sum() < len(ctx.valid)
    assert np.array_equal(make_poses(50, "loop", seed=3).xy, make_poses(50, "loop", seed=3).xy)
    with pytest.raises(ValueError, match="kind must be one of"):
        make_poses(kind="zigzag")


@pytest.mark.parametrize("name", sorted(STRATEGIES))
def test_builtin_strategies_pass_check_strategy(name):
    cls = get_registry(refresh=True).load("strategy", name)
    cases = check_strategy(cls, name, seeds=(0,), n_images=48, may_refuse=REFUSES.get(name, ()),
                           **STRATEGIES[name])
    assert cases >= len(TRAJECTORIES)


def test_parameter_variants_exercise_every_numeric_parameter():
    cls = get_registry().load("strategy", "grid_heading")
    variants = parameter_variants(cls, {"M": 10.0})
    changed = {key for v in variants[1:] for key in v if v[key] != variants[0].get(key)}
    assert {"M", "alpha", "min_images"} <= changed


@pytest.mark.parametrize("name", ["sr", "nsr", "loss", "counts", "localization"])
def test_builtin_metrics_pass_check_metric(name):
    values = check_metric(get_registry().load("metric", name), name)
    assert values


def test_colorhist_passes_check_extractor():
    dim = check_extractor(get_registry().load("extractor", "colorhist"), "colorhist", image_size=16)
    assert dim > 0


@pytest.mark.slow
@pytest.mark.parametrize("name", ["efficientnet_lite0", "alexnet", "resnet18"])
def test_cnn_extractors_pass_check_extractor(name):
    params = {"image_size": 64} if name == "efficientnet_lite0" else {"weights": "none", "image_size": 64}
    assert check_extractor(get_registry().load("extractor", name), name, **params) > 0


def test_builtin_synthetic_dataset_passes_check_dataset(shared_cache):
    from vpcframe.testing import check_dataset

    check_dataset(get_registry().load("dataset", "synthetic"), shared_cache, "synthetic", image_size=16,
                  preset="tiny")


# -- broken plugins fail with the expected messages -------------------------------------------
@dataclass
class GapConfig(StrategyConfig):
    K: int = 3


class Gappy(Strategy):
    """Labels 0 and 2 (no 1) whenever there is more than one image."""

    config_class = GapConfig

    def partition(self, poses, features, seed):
        return np.where(np.arange(len(poses)) % 2 == 0, 0, 2)


class Moody(Strategy):
    """Labels that depend on a global random state, not on the seed."""

    config_class = GapConfig

    def partition(self, poses, features, seed):
        return np.random.permutation(len(poses)) % 1 + (np.random.random() > 2)


class Fussy(Strategy):
    """Rejects its input with a message that names no parameter."""

    config_class = GapConfig

    def check_inputs(self, n_images):
        if n_images < 5:
            raise ValueError("too few")

    def partition(self, poses, features, seed):
        return np.zeros(len(poses), np.int64)


class Impatient(Strategy):
    """Crashes on a single image."""

    config_class = GapConfig

    def partition(self, poses, features, seed):
        return np.zeros(len(poses), np.int64) + 1 // (len(poses) - 1)


def test_broken_strategies_fail_check_strategy_with_clear_messages():
    with pytest.raises(AssertionError, match=r"Gappy\(\) on the 'loop' trajectory \(N=90\), seed 0: "
                                             r"strategy 'strategy_under_test' returned labels that are not "
                                             r"contiguous from 0"):
        check_strategy(Gappy)
    with pytest.raises(AssertionError, match=r"Fussy\(\) on the 'single' trajectory \(N=1\): check_inputs "
                                             r"message names no strategy.<key>: too few"):
        check_strategy(Fussy)
    with pytest.raises(AssertionError, match=r"on the 'single' trajectory \(N=1\), seed 0: partition raised "
                                             r"ZeroDivisionError"):
        check_strategy(Impatient)


class Refusing(Strategy):
    """Refuses a robot that never moves, in partition (not in check_inputs)."""

    config_class = GapConfig

    def partition(self, poses, features, seed):
        if len(poses) > 2 and np.ptp(poses.xy) == 0:
            raise ValueError("strategy.K: the robot never moves")
        return np.zeros(len(poses), np.int64)


def test_a_refusal_in_partition_fails_unless_declared():
    with pytest.raises(AssertionError, match=r"on the 'standing' trajectory \(N=90\), seed 0: partition "
                                             r"raised ValueError\('strategy.K: the robot never moves'\); "
                                             r"refuse such inputs in check_inputs, or declare it with "
                                             r"may_refuse=\('standing',\)"):
        check_strategy(Refusing)
    declared = check_strategy(Refusing, may_refuse=("standing",), seeds=(0,))
    assert declared == 3 * (len(TRAJECTORIES) - 1)  # K=3, 6, 1 on every other trajectory
    with pytest.raises(AssertionError, match=r"may_refuse: \['flying'\] are not trajectories"):
        check_strategy(Refusing, may_refuse=("flying",))


def test_nondeterministic_strategy_fails():
    class Random(Strategy):
        config_class = GapConfig

        def partition(self, poses, features, seed):
            return np.random.default_rng().permutation(len(poses)).astype(np.int64)

    with pytest.raises(AssertionError, match=r"two calls with seed 0 gave different labels"):
        check_strategy(Random)


@dataclass
class LeakyConfig(MetricConfig):
    pass


class Leaky(Metric):
    """Counts every test image, valid or not."""

    config_class = LeakyConfig

    def compute(self, ctx):
        return {"top1_all": float(np.mean(ctx.logits.argmax(1) == np.maximum(ctx.gt_labels, 0)))}


def test_metric_looking_at_invalid_images_fails_check_metric():
    with pytest.raises(AssertionError, match=r"Leaky\(\): top1_all changed with the logits of invalid "
                                             r"test images"):
        check_metric(Leaky)


def test_unknown_parameter_and_bad_extractor_fail():
    with pytest.raises(AssertionError, match=r"\['KK'\] are not fields of GapConfig"):
        check_strategy(Gappy, KK=3)
    from vpcframe.extractors.colorhist import ColorHistExtractor

    class Flat(ColorHistExtractor):
        def preprocess(self, images):
            return super().preprocess(images).flatten(1)

    with pytest.raises(AssertionError, match=r"Flat\(image_size=16\): preprocess gave torch.float32 "
                                             r"\(3, 768\), expected float32 \(3, 3, 16, 16\)"):
        check_extractor(Flat, image_size=16)


def test_console_script_finds_the_installed_scripts_and_names_a_missing_one():
    done = subprocess.run([console_script("vpcframe-plugins")], capture_output=True, text=True, timeout=300)
    assert "strategy" in done.stdout and "location" in done.stdout, done.stderr
    with pytest.raises(FileNotFoundError, match="console script 'vpcframe-no-such-script' is not installed"):
        console_script("vpcframe-no-such-script")
