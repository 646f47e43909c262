"""Config composition: every plugin of every group, typed schemas, third-party plugins."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
from hydra import compose, initialize_config_module
from hydra.errors import ConfigCompositionException
from omegaconf import OmegaConf

from tests.plugin_sources import strategy_module
from vpcframe.config.store import register_configs
from vpcframe.plugins.registry import KINDS, get_registry, to_plugin_config

THIRD_PARTY = strategy_module("Stripes", "return np.zeros(len(poses), dtype=np.int64)",
                              fields="K: int = 3\nwidth_m: float = 7.5")


def compose_config(overrides: list[str]):
    register_configs(get_registry())
    with initialize_config_module(version_base="1.3", config_module="vpcframe.conf"):
        return compose(config_name="config", overrides=overrides)


def group_cases():
    registry = get_registry(refresh=True)
    return [(kind, name) for kind in KINDS for name in registry.names(kind)]


@pytest.mark.parametrize("kind,name", group_cases())
def test_every_plugin_composes_into_its_group(kind, name):
    spec = KINDS[kind]
    if kind == "metric":
        cfg = compose_config([f"metrics=[{name}]"])
        node = cfg.metrics[name]
        assert list(cfg.metrics) == [name]
    else:
        cfg = compose_config([f"{spec.config_group}={name}"])
        node = cfg[spec.config_group]
    assert node.name == name
    cls = get_registry().load(kind, name)
    config = to_plugin_config(cls, node)
    assert isinstance(config, cls.config_class)
    # The stored node carries every field of the plugin's dataclass, with its defaults.
    defaults = OmegaConf.to_container(OmegaConf.structured(cls.config_class))
    assert set(OmegaConf.to_container(node)) == set(defaults)


def test_default_experiment_composition():
    cfg = compose_config([])
    assert cfg.dataset.name == "synthetic"
    assert cfg.strategy.name == "location"
    assert cfg.extractor.name == "efficientnet_lite0"
    assert cfg.trainer.accelerator == "cpu"
    assert cfg.tracking.experiment == "vpcframe"
    assert set(cfg.metrics) == {"sr", "nsr", "loss", "counts", "localization"}


def test_tracking_uri_defaults_to_sqlite_under_outputs_and_env_wins(monkeypatch, tmp_path):
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    cfg = compose_config([f"paths.outputs={tmp_path}/out"])
    assert cfg.tracking.uri == f"sqlite:///{tmp_path}/out/mlflow.db"
    monkeypatch.setenv("MLFLOW_TRACKING_URI", "sqlite:////elsewhere/x.db")
    assert compose_config([]).tracking.uri == "sqlite:////elsewhere/x.db"
    explicit = compose_config(["tracking.uri=sqlite:////explicit.db"])
    assert explicit.tracking.uri == "sqlite:////explicit.db"


@pytest.mark.parametrize("preset", ["cpu", "gpu", "ddp_cpu"])
def test_trainer_presets(preset):
    cfg = compose_config([f"trainer={preset}", "trainer.max_epochs=7"])
    assert cfg.trainer.max_epochs == 7
    assert cfg.trainer.accelerator in ("cpu", "gpu")


@pytest.mark.parametrize("experiment", ["smoke", "paper_nclt", "strategies_sweep"])
def test_experiment_presets_compose(experiment):
    cfg = compose_config([f"experiment={experiment}"])
    assert cfg.strategy.name


@pytest.mark.parametrize("arm,warm,epochs", [("cold", False, 1), ("warm_start", True, 1),
                                             ("epochs3", False, 3)])
def test_discovery_study_arms_compose(arm, warm, epochs):
    cfg = compose_config(["experiment=discovery_study", f"discovery_arm={arm}",
                          "strategy=appearance_graph"])
    assert cfg.discovery.rounds == 3 and cfg.class_target.n_classes == 50
    assert cfg.discovery.warm_start is warm and cfg.trainer.max_epochs == epochs
    assert cfg.strategy.name == "appearance_graph" and cfg.tracking.skip_completed


def test_wrong_type_and_unknown_key_fail_at_composition():
    with pytest.raises(ConfigCompositionException, match="strategy.K"):
        compose_config(["strategy.K=many"])
    with pytest.raises(ConfigCompositionException, match="lerning_rate"):
        compose_config(["model.lerning_rate=0.1"])


def test_unknown_plugin_name_lists_options():
    with pytest.raises(ConfigCompositionException) as exc:
        compose_config(["strategy=does_not_exist"])
    assert "does_not_exist" in str(exc.value)


def test_third_party_strategy_selected_by_name_in_process(plugin_dist):
    plugin_dist("stripes-dist", "0.2", {"vpcframe.strategies": {"stripes": "stripes_mod:Stripes"}},
                {"stripes_mod": THIRD_PARTY})
    cfg = compose_config(["strategy=stripes", "strategy.width_m=2.5"])
    assert cfg.strategy.name == "stripes"
    assert cfg.strategy.width_m == 2.5
    strategy = get_registry().create("strategy", cfg.strategy)
    assert type(strategy).__name__ == "Stripes"


def test_third_party_strategy_through_the_vpcframe_script(plugin_dist):
    root = plugin_dist("stripes-dist", "0.2", {"vpcframe.strategies": {"stripes": "stripes_mod:Stripes"}},
                       {"stripes_mod": THIRD_PARTY})
    env = {**os.environ, "PYTHONPATH": str(root)}
    out = subprocess.run(
        [sys.executable, "-m", "vpcframe.cli.app", "--cfg", "job", "strategy=stripes", "strategy.K=9"],
        capture_output=True, text=True, env=env, timeout=300,
    )
    assert out.returncode == 0, out.stderr
    cfg = OmegaConf.create(out.stdout)
    assert cfg.strategy == {"name": "stripes", "K": 9, "width_m": 7.5}


def test_broken_plugin_only_breaks_runs_that_select_it(plugin_dist):
    plugin_dist("broken-dist", "9.9", {"vpcframe.strategies": {"broken": "broken_cfg_mod:X"}},
                {"broken_cfg_mod": "raise ImportError('missing native lib')\n"})
    errors = register_configs(get_registry())
    assert any("broken-dist==9.9" in str(e) for e in errors)
    assert compose_config(["strategy=location"]).strategy.name == "location"
    cfg = compose_config(["strategy=broken"])
    from vpcframe.plugins.registry import PluginLoadError

    with pytest.raises(PluginLoadError, match="missing native lib"):
        get_registry().create("strategy", cfg.strategy)


def test_registering_again_stores_nothing_unless_the_plugins_changed(plugin_dist):
    from hydra.core.config_store import ConfigStore

    repo = ConfigStore.instance().repo
    register_configs(get_registry())
    location = repo["strategy"]["location.yaml"]
    register_configs(get_registry())  # the console script's check registers a second time
    assert repo["strategy"]["location.yaml"] is location
    plugin_dist("stripes-dist", "1.0", {"vpcframe.strategies": {"stripes": "stripes_again:Stripes"}},
                {"stripes_again": THIRD_PARTY})
    register_configs(get_registry())  # a newly installed plugin is stored
    assert "stripes.yaml" in repo["strategy"]
    assert compose_config(["strategy=stripes"]).strategy.width_m == 7.5
    del repo["vpcframe_schema.yaml"]  # a store emptied meanwhile is filled again
    register_configs(get_registry())
    assert "vpcframe_schema.yaml" in repo and repo["strategy"]["location.yaml"] is not location
