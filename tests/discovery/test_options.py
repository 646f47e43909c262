"""``discovery.*`` checks: ranges, and rounds > 1 only for strategies that use features."""

from __future__ import annotations

import pytest
from omegaconf import OmegaConf

from vpcframe.config.run import check_rounds as validate_discovery_config
from vpcframe.config.schema import DiscoveryConfig
from vpcframe.plugins.registry import get_registry


def strategy(name: str):
    return get_registry().create("strategy", OmegaConf.create({"name": name}))


def test_rounds_above_one_need_a_strategy_with_features():
    with pytest.raises(ValueError, match=r"^discovery.rounds=2 .*'location' uses no features"):
        validate_discovery_config(DiscoveryConfig(rounds=2), strategy("location"))
    validate_discovery_config(DiscoveryConfig(rounds=1), strategy("location"))  # today's run
    for name in ("location_appearance", "appearance_graph", "time_appearance"):
        validate_discovery_config(DiscoveryConfig(rounds=3, warm_start=True), strategy(name))


@pytest.mark.parametrize("values, key", [({"rounds": 0}, "discovery.rounds"),
                                         ({"rounds": 1.5}, "discovery.rounds"),
                                         ({"warm_start": "yes"}, "discovery.warm_start")])
def test_out_of_range_values_name_the_key(values, key):
    with pytest.raises(ValueError, match=rf"^{key} must be"):
        DiscoveryConfig(**values)


def test_load_run_checks_discovery_before_any_data(tmp_path):
    from hydra import compose, initialize_config_module

    from vpcframe.config.run import load_run as build_parts
    from vpcframe.config.store import register_configs

    register_configs(get_registry())
    with initialize_config_module(version_base="1.3", config_module="vpcframe.conf"):
        cfg = compose(config_name="config",
                      overrides=["strategy=time", "extractor=colorhist", "discovery.rounds=2",
                                 f"paths.outputs={tmp_path}"])
        default = compose(config_name="config", overrides=["extractor=colorhist"])
    with pytest.raises(ValueError, match="discovery.rounds"):
        build_parts(cfg)
    assert not any(tmp_path.iterdir())  # nothing was generated or loaded
    parts = build_parts(default)
    assert (parts.config.discovery.rounds, parts.config.discovery.warm_start) == (1, False)
