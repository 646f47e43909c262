"""Regression tests of the plugin author's four bugs (issue 13): unknown plugin keys, a broken
plugin chosen with overrides, exceptions inside plugin calls, load-order dependent breakage."""

from __future__ import annotations

import dataclasses
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_module

from tests.plugin_sources import strategy_module
from vpcframe.config.plugin_overrides import check_argv, check_overrides, check_plugin_sections
from vpcframe.config.store import register_configs
from vpcframe.plugins.calls import PluginCallError, PluginValueError
from vpcframe.plugins.keys import UnknownPluginKeyError
from vpcframe.plugins.registry import PluginLoadError, PluginRegistry, get_registry
from vpcframe.stages.evaluate import score
from vpcframe.stages.partition import partition_training
from vpcframe.stages.sessions import load_sessions
from vpcframe.types import Poses

HEADING_BANDS = strategy_module("HeadingBands", """
    where = equal_intervals(cue_values(poses, "location"), self.config.K)
    sector = heading_bins(poses.yaw, 360.0 / self.config.n_headings)
    if self.config.n_headings == 13:  # a deliberate bug: keys of different lengths
        sector = sector[:-1]
    if self.config.n_headings == 7:
        raise ZeroDivisionError("sectors of 7 are unlucky")
    return group_labels(where, sector)
""", fields="K: int = 10\nn_headings: int = 4",
    imports="from vpcframe.api import cue_values, equal_intervals, group_labels, heading_bins")


def bands_dist(plugin_dist) -> Path:
    return plugin_dist("heading-bands", "0.4.2",
                       {"vpcframe.strategies": {"heading_bands": "bands_mod:HeadingBands"}},
                       {"bands_mod": HEADING_BANDS})


def poses(n: int = 40) -> Poses:
    return Poses(np.arange(n, dtype=np.int64) * 1000, np.stack([np.arange(n) * 2.0, np.zeros(n)], 1),
                 np.linspace(0, 6, n))


# -- 1. unknown keys of a plugin section ---------------------------------------------------------
#: (override without its "+", plugin, distribution, suggestion, the prefixes tried: "" set,
#: "+" add, "++" force-add)
TYPOS = [
    ("strategy.n_heading=3", "heading_bands", "heading-bands==0.4.2", "n_headings", ("", "+", "++")),
    ("dataset.presett=tiny", "synthetic", "vpcframe-synthetic==", "preset", ("", "+")),
    ("extractor.image_sise=64", "efficientnet_lite0", "vpcframe==", "image_size", ("", "+")),
    ("metrics.sr.top_k=[3]", "sr", "vpcframe==", "topk", ("", "+")),
]
#: (override, where, plugin, distribution, suggestion)
CASES = [(prefix + override, override.split("=")[0], plugin, dist, close)
         for override, plugin, dist, close, prefixes in TYPOS for prefix in prefixes]


@pytest.mark.parametrize("override,where,plugin,dist,close", CASES)
def test_unknown_plugin_key_names_plugin_distribution_fields_and_close_match(
        plugin_dist, override, where, plugin, dist, close):
    bands_dist(plugin_dist)
    extra = ["strategy=heading_bands"] if override.lstrip("+").startswith("strategy") else []
    with pytest.raises(UnknownPluginKeyError) as exc:
        check_overrides([*extra, override])
    message = str(exc.value)
    assert message.startswith(f"{where}: ")
    assert f"plugin {plugin!r}" in message and dist in message
    assert f"did you mean {close!r}" in message
    valid = [f.name for f in dataclasses.fields(get_registry().load(exc.value.kind, plugin).config_class)]
    assert f"valid keys: {', '.join(valid)}" in message


@pytest.mark.parametrize("overrides, message", [
    (["strategy=locaton"], r"unknown strategy plugin 'locaton'; available strategy plugins: "
                           r"adaptive_cells, .*did you mean 'location'\?$"),
    (["strategy=time,locaton"], r"unknown strategy plugin 'locaton'.*did you mean 'location'\?$"),
    (["metrics=[sr,losss]"], r"unknown metric plugin 'losss'; available metric plugins: counts, "
                             r".*did you mean 'loss'\?$"),
    (["strategy=time", "strategy.name=location"],
     r"^strategy.name is not a settable key: the plugin is chosen with strategy=time, which sets it$"),
    (["metrics.sr.name=nsr"], r"^metrics.sr.name is not a settable key: .*metrics=\[...,sr\]"),
])
def test_unknown_choices_and_name_keys_fail_in_one_line(overrides, message):
    with pytest.raises((KeyError, ValueError)) as caught:
        check_overrides(overrides)
    assert "\n" not in str(caught.value)
    assert re.search(message, str(caught.value)), str(caught.value)


def test_a_valid_plugin_key_and_a_sweep_of_plugins_are_checked_per_choice(plugin_dist):
    bands_dist(plugin_dist)
    check_overrides(["strategy=heading_bands", "strategy.n_headings=2", "+strategy.K=5"])
    # +strategy.n_headings is valid for heading_bands but not for location: the sweep fails.
    with pytest.raises(UnknownPluginKeyError, match="strategy plugin 'location'"):
        check_overrides(["strategy=heading_bands,location", "++strategy.n_headings=2", "seed=0,1"])


def test_the_plugins_an_experiment_picks_are_the_ones_checked():
    """An experiment's defaults choose plugins the command line does not name: the keys are
    checked against those (experiment/paper_nclt.yaml: dataset nclt; discovery_study.yaml:
    strategy location_appearance), not against config.yaml's defaults."""
    with pytest.raises(UnknownPluginKeyError, match=r"^dataset\.preset: .*dataset plugin 'nclt'"):
        check_overrides(["experiment=paper_nclt", "dataset.preset=tiny"])
    check_overrides(["experiment=paper_nclt", "dataset.camera=2"])
    with pytest.raises(UnknownPluginKeyError, match=r"strategy plugin 'location'"):
        check_overrides(["strategy.n_appearance=3"])
    check_overrides(["experiment=discovery_study", "strategy.n_appearance=3"])
    with pytest.raises(UnknownPluginKeyError, match=r"strategy plugin 'time'"):
        check_overrides(["experiment=discovery_study", "strategy=time", "strategy.n_appearance=3"])


def test_a_preset_yaml_on_the_search_path_is_a_choice_checked_as_its_plugin(tmp_path):
    """docs/PLUGINS.md: a preset yaml (``defaults: [<entry point>, _self_]``) in a folder given
    with ``hydra.searchpath`` is selectable, and keys set beside it are checked against the
    plugin it presets."""
    (tmp_path / "strategy").mkdir()
    (tmp_path / "strategy" / "coarse_places.yaml").write_text(
        "defaults:\n  - location\n  - _self_\nK: 7\n")
    search = f"hydra.searchpath=[file://{tmp_path}]"
    check_overrides([search, "strategy=coarse_places", "strategy.K=9", "seed=0,1"])
    with pytest.raises(UnknownPluginKeyError, match=r"^strategy\.KK: .*strategy plugin 'location'"):
        check_overrides([search, "strategy=coarse_places", "strategy.KK=9"])
    with pytest.raises(KeyError, match=r"unknown strategy plugin 'coarse_place'.*'coarse_places'"):
        check_overrides([search, "strategy=coarse_place"])
    with pytest.raises(KeyError, match=r"unknown strategy plugin 'coarse_places'"):
        check_overrides(["strategy=coarse_places"])  # not on the search path: not an option


def test_a_config_dir_joins_the_search_path_of_the_check(tmp_path):
    """``--config-dir`` (``-cd``) adds a folder as Hydra does: its experiment's plugins are the
    ones checked, and its presets are choices (the folder's name may hold a space)."""
    folder = tmp_path / "my configs"
    (folder / "experiment").mkdir(parents=True)
    (folder / "experiment" / "by_time.yaml").write_text(
        "# @package _global_\ndefaults:\n  - override /strategy: time\n")
    (folder / "strategy").mkdir()
    (folder / "strategy" / "coarse_places.yaml").write_text("defaults:\n  - location\n  - _self_\n")
    with pytest.raises(UnknownPluginKeyError, match=r"strategy\.n_appearance: .*plugin 'time'"):
        check_argv(["--config-dir", str(folder), "experiment=by_time", "strategy.n_appearance=3"])
    check_argv(["-cd", str(folder), "strategy=coarse_places", "strategy.K=3"])
    with pytest.raises(UnknownPluginKeyError, match=r"plugin 'location'"):
        check_argv(["-cd", str(folder), "strategy=coarse_places", "strategy.KK=3"])
    check_argv(["--config-name", "elsewhere", "strategy.KK=3"])  # another primary config: Hydra's


def test_a_composed_extra_key_is_never_dropped(plugin_dist):
    """The original bug: ``+strategy.n_heading=3`` composed, then silently dropped on build."""
    bands_dist(plugin_dist)
    register_configs(get_registry())
    with initialize_config_module(version_base="1.3", config_module="vpcframe.conf"):
        cfg = compose(config_name="config", overrides=["strategy=heading_bands", "+strategy.n_heading=3"])
    with pytest.raises(UnknownPluginKeyError, match=r"did you mean 'n_headings'"):
        check_plugin_sections(cfg)
    with pytest.raises(UnknownPluginKeyError, match=r"strategy\.n_heading: .*heading-bands==0\.4\.2"):
        get_registry().create("strategy", cfg.strategy)


def test_vpcframe_script_fails_on_plus_key_before_running(plugin_dist, tmp_path):
    root = bands_dist(plugin_dist)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")])}
    for override in ("+strategy.n_heading=3", "strategy.n_heading=3"):
        out = subprocess.run(
            [sys.executable, "-m", "vpcframe.cli.app", "strategy=heading_bands", override,
             f"paths.outputs={tmp_path}/out", "dataset.preset=tiny"],
            capture_output=True, text=True, env=env, timeout=300)
        assert out.returncode == 1, out.stderr
        last = out.stderr.strip().splitlines()[-1]
        assert last.startswith("vpcframe: error: strategy.n_heading: 'n_heading' is not a parameter "
                               "of strategy plugin 'heading_bands' (heading-bands==0.4.2"), last
        assert "did you mean 'n_headings'" in last
        assert not (tmp_path / "out" / "mlflow.db").exists()  # nothing ran


# -- 2. a broken plugin chosen with overrides: its load error wins -------------------------------
def test_broken_plugin_with_overrides_reports_its_load_error(plugin_dist, tmp_path):
    root = plugin_dist("mine-dist", "0.0.1", {"vpcframe.strategies": {"mine": "mine_mod:Mine"}},
                       {"mine_mod": "import numpy_but_misspelt\n"})
    with pytest.raises(PluginLoadError, match=r"mine-dist==0\.0\.1.*numpy_but_misspelt"):
        check_overrides(["strategy=mine", "strategy.K=10"])
    env = {**os.environ, "PYTHONPATH": str(root)}
    out = subprocess.run([sys.executable, "-m", "vpcframe.cli.app", "--cfg", "job", "strategy=mine",
                          "strategy.K=10"], capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 1
    last = out.stderr.strip().splitlines()[-1]
    assert "not in struct" not in out.stderr
    assert last.startswith("vpcframe: error: strategy plugin 'mine' from distribution mine-dist==0.0.1")
    assert "ModuleNotFoundError" in last and "numpy_but_misspelt" in last


# -- 3. exceptions inside plugin calls are wrapped -----------------------------------------------
def test_exception_in_partition_names_plugin_distribution_and_call(plugin_dist):
    bands_dist(plugin_dist)
    registry = get_registry()
    ok = partition_training(registry.create("strategy", {"name": "heading_bands", "n_headings": 2}),
                            poses(), None, seed=0)
    assert ok.n_classes > 1
    for n_headings, original in ((7, ZeroDivisionError), (13, ValueError)):
        strategy = registry.create("strategy", {"name": "heading_bands", "n_headings": n_headings})
        with pytest.raises(PluginCallError) as exc:
            partition_training(strategy, poses(), None, seed=0)
        message = str(exc.value)
        assert "\n" not in message
        assert message.startswith("strategy plugin 'heading_bands' (heading-bands==0.4.2) failed in "
                                  f"partition(poses, features, seed): {original.__name__}: ")
        assert isinstance(exc.value.__cause__, original)
    # The helper's own error (keys of different lengths) is attributed to the plugin that called it.
    assert "same length" in message and isinstance(exc.value, ValueError)


METRIC = '''
from vpcframe.api import Metric
class Flaky(Metric):
    def compute(self, ctx):
        return {"x": 1.0 / 0}
'''

DATASET = '''
from vpcframe.api import Dataset
class NoDisk(Dataset):
    def load(self, image_size, cache_dir):
        raise OSError("disk on fire")
'''


def test_exception_in_compute_and_load_is_wrapped(plugin_dist, tmp_path):
    plugin_dist("flaky-metrics", "2.0", {"vpcframe.metrics": {"flaky": "flaky_mod:Flaky"},
                                         "vpcframe.datasets": {"nodisk": "nodisk_mod:NoDisk"}},
                {"flaky_mod": METRIC, "nodisk_mod": DATASET})
    registry = get_registry()
    with pytest.raises(PluginCallError, match=r"^metric plugin 'flaky' \(flaky-metrics==2\.0\) failed in "
                                              r"compute\(ctx\): ZeroDivisionError: float division by zero$"):
        score({"flaky": registry.create("metric", {"name": "flaky"})}, None)
    with pytest.raises(PluginCallError, match=r"^dataset plugin 'nodisk' \(flaky-metrics==2\.0\) failed "
                                              r"in load\(image_size, cache_dir\): OSError: disk on fire$"):
        load_sessions(registry.create("dataset", {"name": "nodisk"}), 32, tmp_path)


def test_exception_in_extract_is_wrapped(plugin_dist):
    plugin_dist("bad-ex", "0.1", {"vpcframe.extractors": {"bad_hist": "bad_ex_mod:BadHist"}},
                {"bad_ex_mod": '''
from vpcframe.extractors.colorhist import ColorHistExtractor
class BadHist(ColorHistExtractor):
    def preprocess(self, images):
        raise IndexError("channel 4 of 3")
'''})
    from vpcframe.features.extract import extract_descriptors

    extractor = get_registry().create("extractor", {"name": "bad_hist", "image_size": 16})
    with pytest.raises(PluginCallError, match=r"^extractor plugin 'bad_hist' \(bad-ex==0\.1\) failed in "
                                              r"extract: .*IndexError: channel 4 of 3$"):
        extract_descriptors(extractor, np.zeros((3, 16, 16, 3), np.uint8), progress=False)


def test_a_value_error_stays_a_value_error():
    err = PluginValueError("strategy", "x", "d==1", "partition()", ValueError("strategy.K bad"))
    assert isinstance(err, ValueError) and isinstance(err, PluginCallError)


# -- 4. broken-ness does not depend on load order ------------------------------------------------
def _package_dist(plugin_dist) -> None:
    """A distribution whose package ``__init__`` imports both plugin modules; one is broken."""
    root = plugin_dist("twins", "1.0", {"vpcframe.strategies": {"good_twin": "twins.good:Good",
                                                                "bad_twin": "twins.bad:Bad"}}, {})
    pkg = root / "twins"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("from twins import good, bad  # noqa\n")
    (pkg / "good.py").write_text(textwrap.dedent(HEADING_BANDS).replace("HeadingBands", "Good"))
    (pkg / "bad.py").write_text("import a_dependency_that_is_not_installed\n")


def _states(order: list[str]) -> dict[str, bool]:
    registry = PluginRegistry()
    states = {}
    for name in order:
        try:
            registry.load("strategy", name)
            states[name] = True
        except PluginLoadError as exc:
            assert "a_dependency_that_is_not_installed" in str(exc)
            states[name] = False
    return states


@pytest.mark.parametrize("order", [["good_twin", "bad_twin"], ["bad_twin", "good_twin"]])
def test_broken_ness_is_independent_of_load_order(plugin_dist, order):
    _package_dist(plugin_dist)
    try:
        # Twice in one process, with fresh registries: the half-imported twins.good of a failed
        # attempt must not make a later attempt succeed.
        assert _states(order) == {"good_twin": False, "bad_twin": False}
        assert _states(order[::-1]) == {"good_twin": False, "bad_twin": False}
    finally:
        for module in [m for m in sys.modules if m == "twins" or m.startswith("twins.")]:
            del sys.modules[module]
        get_registry(refresh=True)


# -- the plugin API version ----------------------------------------------------------------------
VERSIONED = '''
from vpcframe.api import Strategy
import numpy as np
class Old(Strategy):
    plugin_api_version = {version}
    def partition(self, poses, features, seed):
        return np.zeros(len(poses), np.int64)
'''


def test_registry_refuses_a_plugin_written_for_another_api_version(plugin_dist):
    from vpcframe.api import PLUGIN_API_VERSION

    plugin_dist("api-dists", "3.0", {"vpcframe.strategies": {"future": "future_mod:Old",
                                                             "current": "current_mod:Old"}},
                {"future_mod": VERSIONED.format(version=PLUGIN_API_VERSION + 1),
                 "current_mod": VERSIONED.format(version=PLUGIN_API_VERSION)})
    registry = get_registry()
    with pytest.raises(PluginLoadError) as exc:
        registry.load("strategy", "future")
    assert (f"Old declares plugin_api_version={PLUGIN_API_VERSION + 1}, but this vpcframe provides "
            f"plugin API version {PLUGIN_API_VERSION}") in str(exc.value)
    assert "api-dists==3.0" in str(exc.value)
    assert registry.load("strategy", "current").plugin_api_version == PLUGIN_API_VERSION


def test_public_api_names_import_and_stay_light():
    code = ("import sys, vpcframe.api as api; [getattr(api, n) for n in api.__all__]; "
            "print(sorted({m.split('.')[0] for m in sys.modules} & {'torch', 'sklearn', 'mlflow'}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"
