"""The entry-point registry: built-ins, third-party distributions, unknown and broken plugins."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import tomllib

from tests.plugin_sources import strategy_module
from vpcframe.plugins.contracts import Strategy
from vpcframe.plugins.registry import (
    KINDS,
    PluginClashError,
    PluginLoadError,
    PluginRegistry,
    UnknownPluginError,
    get_registry,
)

REPO = Path(__file__).resolve().parents[2]

THIRD_PARTY_STRATEGY = strategy_module(
    "EveryOther", "return (np.arange(len(poses)) % 2).astype(np.int64)",
    doc="Alternating labels 0, 1, 0, 1, ... (a throw-away test strategy).")


def declared_entry_points() -> dict[str, dict[str, str]]:
    with open(REPO / "pyproject.toml", "rb") as f:
        return tomllib.load(f)["project"]["entry-points"]


def test_builtins_come_from_vpcframe_distribution_entry_points():
    registry = get_registry(refresh=True)
    declared = declared_entry_points()
    for kind, spec in KINDS.items():
        names = registry.names(kind)
        for name in declared[spec.entry_point_group]:
            assert name in names
            info = registry.info(kind, name)
            assert info.dist_name == "vpcframe"
            assert info.ok, info.error


def test_the_repository_plugin_distributions_register_from_their_own_distribution():
    """plugins/*/ (installed by make setup) register like third parties: the default dataset
    ``synthetic`` comes from ``vpcframe-synthetic``, not from vpcframe."""
    registry = get_registry(refresh=True)
    group_kind = {spec.entry_point_group: kind for kind, spec in KINDS.items()}
    seen = {}
    for pyproject in sorted((REPO / "plugins").glob("*/pyproject.toml")):
        with open(pyproject, "rb") as f:
            project = tomllib.load(f)["project"]
        for group, names in project.get("entry-points", {}).items():  # a Hydra plugin has none
            for name in names:
                info = registry.info(group_kind[group], name)
                assert (info.dist_name, info.ok) == (project["name"], True), (name, info.error)
                seen[name] = project["name"]
    assert seen["synthetic"] == "vpcframe-synthetic"
    assert "synthetic" not in declared_entry_points()["vpcframe.datasets"]


def test_unknown_name_lists_available_names():
    registry = get_registry(refresh=True)
    with pytest.raises(UnknownPluginError) as exc:
        registry.load("strategy", "no_such_strategy")
    message = str(exc.value)
    assert "no_such_strategy" in message
    for name in ("time", "location", "time_appearance", "location_appearance"):
        assert name in message
    assert "vpcframe.strategies" in message


def test_unknown_kind_is_rejected():
    with pytest.raises(ValueError, match="unknown plugin kind 'widget'"):
        get_registry().names("widget")


def test_third_party_distribution_is_found_and_created(plugin_dist):
    plugin_dist("every-other", "0.3.1",
                {"vpcframe.strategies": {"every_other": "every_other_mod:EveryOther"}},
                {"every_other_mod": THIRD_PARTY_STRATEGY})
    registry = get_registry()
    assert "every_other" in registry.names("strategy")
    info = registry.info("strategy", "every_other")
    assert (info.dist_name, info.dist_version, info.ok) == ("every-other", "0.3.1", True)
    strategy = registry.create("strategy", {"name": "every_other", "K": 2})
    assert isinstance(strategy, Strategy)
    assert strategy.config.K == 2


def test_broken_plugin_reports_distribution_version_and_exception(plugin_dist):
    plugin_dist(
        "broken-dist", "9.9",
        {"vpcframe.strategies": {"broken": "broken_mod:Nothing"}},
        {"broken_mod": "import this_module_does_not_exist_anywhere\n"},
    )
    registry = get_registry()
    with pytest.raises(PluginLoadError) as exc:
        registry.load("strategy", "broken")
    message = str(exc.value)
    assert "broken-dist==9.9" in message
    assert "ModuleNotFoundError" in message and "this_module_does_not_exist_anywhere" in message
    assert "broken_mod:Nothing" in message
    # Nothing else is affected.
    assert registry.load("strategy", "location").__name__ == "LocationStrategy"
    infos = {(i.kind, i.name): i for i in registry.describe()}
    assert not infos[("strategy", "broken")].ok
    assert infos[("strategy", "location")].ok


def test_object_that_is_not_a_plugin_is_reported_broken(plugin_dist):
    plugin_dist("wrong-kind", "1.0", {"vpcframe.metrics": {"not_a_metric": "wrong_mod:Thing"}},
                {"wrong_mod": "class Thing:\n    pass\n"})
    with pytest.raises(PluginLoadError, match="is not a subclass of vpcframe.plugins.contracts.Metric"):
        get_registry().load("metric", "not_a_metric")


def test_two_distributions_claiming_one_name_is_an_error(plugin_dist):
    plugin_dist("claim-a", "1.0", {"vpcframe.strategies": {"clash": "clash_a:EveryOther"}},
                {"clash_a": THIRD_PARTY_STRATEGY})
    plugin_dist("claim-b", "1.0", {"vpcframe.strategies": {"clash": "clash_b:EveryOther"}},
                {"clash_b": THIRD_PARTY_STRATEGY})
    with pytest.raises(PluginClashError) as caught:
        get_registry().load("strategy", "clash")
    message = str(caught.value)
    assert "claim-a==1.0 (clash_a:EveryOther)" in message and "claim-b==1.0" in message
    assert "strategy=clash@claim-a" in message and "strategy=clash@claim-b" in message
    assert "VPCFRAME_DISABLE_PLUGINS=claim-a" in message
    registry = get_registry()
    assert {"clash@claim-a", "clash@claim-b"} <= set(registry.names("strategy"))
    assert "clash" not in registry.names("strategy")
    assert registry.load("strategy", "clash@claim_A").__module__ == "clash_a"  # pip's name rules
    assert registry.create("strategy", {"name": "clash@claim-b"}).config.name == "clash@claim-b"
    without_b = PluginRegistry(disabled=["Claim_B"])
    assert without_b.load("strategy", "clash").__module__ == "clash_a"
    assert "clash" in without_b.names("strategy")


def test_vpcframe_plugins_lists_every_plugin_one_line_each(plugin_dist):
    root = plugin_dist("broken-dist", "9.9", {"vpcframe.extractors": {"broken_ex": "broken_ex_mod:X"}},
                       {"broken_ex_mod": "raise RuntimeError('boom at import')\n"})
    env = {**os.environ, "PYTHONPATH": str(root)}
    out = subprocess.run([sys.executable, "-m", "vpcframe.cli.plugins_cmd"], capture_output=True,
                         text=True, env=env, timeout=300)
    assert out.returncode == 1, out.stderr  # a broken plugin is flagged in the exit code
    lines = out.stdout.strip().splitlines()
    by_name = {line.split()[1]: line for line in lines}
    declared = declared_entry_points()
    expected = {name for eps in declared.values() for name in eps} | {"broken_ex"}
    assert expected <= set(by_name)
    assert by_name["location"].split()[:3] == ["strategy", "location", f"vpcframe=={_version()}"]
    assert by_name["location"].rstrip().endswith("ok")
    assert "broken-dist==9.9" in by_name["broken_ex"]
    assert "broken: RuntimeError: boom at import" in by_name["broken_ex"]


def _version() -> str:
    from vpcframe import __version__

    return __version__


def test_create_names_the_bad_key_with_its_group():
    registry = get_registry(refresh=True)
    with pytest.raises(ValueError, match=r"strategy\.K: .*could not be converted"):
        registry.create("strategy", {"name": "location", "K": "many"})
    unknown = (r"strategy\.KK: 'KK' is not a parameter of strategy plugin 'location' \(vpcframe==.*"
               r"valid keys: name, K; did you mean 'K'\?")
    with pytest.raises(ValueError, match=unknown):
        registry.create("strategy", {"name": "location", "KK": 3})
