"""Contract properties of every registered strategy (built-in, installed, or from a throw-away
distribution this module creates): one int64 label per image, contiguous 0..C-1, deterministic
for a seed, inputs left untouched, stats consistent with the labels."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from vpcframe.plugins.registry import get_registry
from vpcframe.strategies.stats import partition_stats
from vpcframe.types import Poses

THROWAWAY_DIST = "vpcframe-test-runs"
THROWAWAY_NAME = "test_runs"
THROWAWAY_MODULE = "vpcframe_test_runs_strategy"
THROWAWAY_SOURCE = '''
from __future__ import annotations
from dataclasses import dataclass
import numpy as np
from vpcframe.plugins.contracts import Strategy, StrategyConfig

@dataclass
class RunsConfig(StrategyConfig):
    run_length: int = 3
    def __post_init__(self):
        if not isinstance(self.run_length, int) or self.run_length < 1:
            raise ValueError(f"strategy.run_length must be an integer >= 1, got {self.run_length!r}")

class RunsStrategy(Strategy):
    """Classes are runs of ``run_length`` consecutive images."""
    config_class = RunsConfig
    def partition(self, poses, features, seed):
        return (np.arange(len(poses)) // self.config.run_length).astype(np.int64)
'''

#: Names registered when the tests were collected, plus the throw-away one added by the fixture.
COLLECTED = get_registry().names("strategy")
BUILTIN = {
    "time", "location", "time_appearance", "location_appearance",
    "grid_heading", "adaptive_cells", "appearance_graph",
}


@pytest.fixture
def registry(plugin_dist):
    plugin_dist(
        THROWAWAY_DIST, "0.1",
        {"vpcframe.strategies": {THROWAWAY_NAME: f"{THROWAWAY_MODULE}:RunsStrategy"}},
        {THROWAWAY_MODULE: THROWAWAY_SOURCE},
    )
    return get_registry()


def test_throwaway_strategy_is_found_through_its_entry_point(registry):
    assert THROWAWAY_NAME not in COLLECTED
    names = registry.names("strategy")
    assert set(names) == set(COLLECTED) | {THROWAWAY_NAME}
    assert BUILTIN <= set(names)
    info = registry.info("strategy", THROWAWAY_NAME)
    assert info.ok and info.dist_name == THROWAWAY_DIST and info.dist_version == "0.1"


# -- generated inputs --------------------------------------------------------------------------


@st.composite
def trajectories(draw, n: int) -> Poses:
    """A random drive of n images: turns, stops, repeated timestamps, revisits of the start."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    stop_share = draw(st.sampled_from([0.0, 0.3, 0.8]))
    speed = np.where(rng.random(n) < stop_share, 0.0, rng.uniform(0.2, 3.0, n))
    yaw = np.cumsum(rng.normal(0.0, draw(st.sampled_from([0.05, 0.5, 2.0])), n))
    steps = np.column_stack([np.cos(yaw), np.sin(yaw)]) * speed[:, None]
    xy = np.cumsum(steps, axis=0) - steps[0]
    if draw(st.booleans()):  # come back over the first part of the route
        half = n // 2
        xy[half:] = xy[: n - half] + rng.normal(0.0, 0.5, (n - half, 2))
        yaw[half:] = yaw[: n - half]
    dt = rng.choice([0, 100_000, 200_000, 5_000_000], size=n, p=[0.1, 0.5, 0.3, 0.1])
    return Poses(np.cumsum(dt).astype(np.int64), xy, yaw)


@st.composite
def features_for(draw, n: int) -> np.ndarray:
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    n_distinct = draw(st.integers(1, max(1, n)))
    base = rng.normal(size=(n_distinct, 6)).astype(np.float32)
    return base[rng.integers(0, n_distinct, n)]  # duplicates included (a robot standing still)


def small_params(name: str, n: int, config_class: type) -> st.SearchStrategy[dict]:
    """Parameters that keep every strategy fast on n <= 60 images."""
    K = st.integers(1, n)
    pca = st.one_of(st.none(), st.integers(1, 4))
    if name in ("time", "location"):
        return st.fixed_dictionaries({"K": K})
    if name in ("time_appearance", "location_appearance"):
        return st.fixed_dictionaries({
            "K": K, "n_appearance": st.integers(1, min(n, 5)), "min_class_size": st.integers(1, 6),
            "pca_dim": pca, "normalize": st.booleans(),
            "kmeans": st.sampled_from(["auto", "full", "minibatch"]), "n_init": st.integers(1, 2),
        })
    if name == "grid_heading":
        return st.fixed_dictionaries({
            "M": st.floats(0.5, 50.0), "alpha": st.sampled_from([15.0, 30.0, 45.0, 100.0, 360.0]),
            "min_images": st.integers(1, 4), "small_classes": st.sampled_from(["merge", "drop"]),
        })
    if name == "adaptive_cells":
        return st.integers(1, 20).flatmap(lambda img_max: st.fixed_dictionaries({
            "img_max": st.just(img_max), "img_min": st.integers(1, min(img_max, n)),
            "heading_bins": st.integers(1, 4), "min_cell_m": st.sampled_from([0.1, 1.0, 5.0]),
            "small_classes": st.sampled_from(["merge", "drop"]),
        }))
    if name == "appearance_graph":
        return st.fixed_dictionaries({
            "K": K, "n_neighbors": st.integers(1, 6), "linkage": st.sampled_from(["ward", "average"]),
            "pca_dim": pca, "normalize": st.booleans(), "max_segments": st.integers(2, 80),
            "heading_scale_m": st.sampled_from([0.0, 10.0]),
        })
    if name == THROWAWAY_NAME:
        return st.fixed_dictionaries({"run_length": st.integers(1, 5)})
    # Another installed strategy: only the project-wide count key is known.
    fields = {f.name for f in dataclasses.fields(config_class)}
    return st.fixed_dictionaries({"K": K}) if "K" in fields else st.just({})


# -- the properties ----------------------------------------------------------------------------


@pytest.mark.parametrize("name", COLLECTED + [THROWAWAY_NAME])
@settings(max_examples=12, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(data=st.data())
def test_partition_contract(registry, name, data):
    cls = registry.load("strategy", name)
    n = data.draw(st.integers(1, 60), label="n_images")
    poses = data.draw(trajectories(n), label="poses")
    params = data.draw(small_params(name, n, cls.config_class), label="params")
    strategy = registry.create("strategy", {"name": name, **params})
    features = data.draw(features_for(n)) if strategy.needs_features else None
    seed = data.draw(st.integers(0, 2**31), label="seed")

    before = (poses.utime.copy(), poses.xy.copy(), poses.yaw.copy(),
              None if features is None else features.copy())
    strategy.check_inputs(n)
    try:
        labels = strategy.partition(poses, features, seed)
    except ValueError as exc:  # data-dependent refusal: must name the parameter responsible
        assert "strategy." in str(exc) and "leaves no class" in str(exc), exc
        assume(False)

    assert isinstance(labels, np.ndarray) and labels.dtype == np.int64 and labels.shape == (n,)
    n_classes = int(labels.max()) + 1
    assert labels.min() == 0
    assert set(np.unique(labels).tolist()) == set(range(n_classes)), "labels not contiguous"
    again = registry.create("strategy", {"name": name, **params}).partition(poses, features, seed)
    np.testing.assert_array_equal(labels, again, err_msg="not deterministic for a seed")
    for original, now in zip(before, (poses.utime, poses.xy, poses.yaw, features)):
        if original is not None:
            np.testing.assert_array_equal(original, now, err_msg="partition modified its inputs")

    stats = partition_stats(labels)
    sizes = np.bincount(labels)
    assert stats["n_classes"] == n_classes
    assert stats["size_min"] == sizes.min() >= 1
    assert stats["size_max"] == sizes.max() <= n
    assert stats["size_min"] <= stats["size_median"] <= stats["size_max"]

    if name in BUILTIN:  # built-ins number classes in order of first appearance
        _, first = np.unique(labels, return_index=True)
        assert np.all(np.diff(first) > 0)
    if "K" in params and name in ("time", "location"):
        assert n_classes <= params["K"]
    if name == "appearance_graph":
        assert n_classes == params["K"]
    if name in ("time_appearance", "location_appearance"):
        assert n_classes <= params["K"] * params["n_appearance"]
