"""The run object: the whole config validated once into frozen dataclasses (seed, tracking, plots
and paths included); "does not change results" declared once, read by the config hash and the
report; a new section added the documented way (docs/ARCHITECTURE.md) needs no other edit."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import pytest
from hydra import compose, initialize_config_module
from hydra.core.config_store import ConfigStore

from vpcframe.config.digest import EXCLUDED_KEYS, config_hash
from vpcframe.config.run import load_run
from vpcframe.config.schema import RootConfig, Section, neutral, result_neutral_keys
from vpcframe.config.store import SCHEMA_NAME, register_configs
from vpcframe.plugins.registry import get_registry
from vpcframe.tracking.sweep_labels import is_result_neutral as _neutral
from vpcframe.validation import check_int

QUICK = ["extractor=colorhist", "strategy=time"]


def composed(overrides: list[str]):
    register_configs(get_registry())
    with initialize_config_module(version_base="1.3", config_module="vpcframe.conf"):
        return compose(config_name="config", overrides=[*QUICK, *overrides])


def test_every_section_is_validated_and_the_run_object_is_frozen(tmp_path):
    run = load_run(composed([f"paths.outputs={tmp_path}", "seed=4", "plots.gallery_classes=3"]))
    assert (run.seed, run.config.plots.gallery_classes) == (4, 3)
    assert run.config.tracking.uri == f"sqlite:///{tmp_path}/mlflow.db"  # resolved
    assert run.cache_dir == tmp_path / "cache" and run.resolved["seed"] == 4
    with pytest.raises(dataclasses.FrozenInstanceError):
        run.strategy = None  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError, match="frozen"):
        run.config.tracking.experiment = "other"
    bad = [("seed=-1", "seed must be an integer in [0, 2**32 - 1 = 4294967295], got -1"),
           ("seed=4294967296", "seed must be an integer in [0, 2**32 - 1"),
           ("plots.gallery_classes=0", "plots.gallery_classes must be an integer >= 1, got 0"),
           ("tracking.objective=sr_top5", "tracking.objective: expected a logged metric key")]
    for override, message in bad:
        with pytest.raises(ValueError) as info:
            load_run(composed([f"paths.outputs={tmp_path}", override]))
        assert str(info.value).startswith(message) and "\n" not in str(info.value)
    assert not any(tmp_path.iterdir())  # nothing written before the config is valid


def test_result_neutral_keys_are_declared_once_and_read_by_the_hash_and_the_report():
    keys = result_neutral_keys()
    assert EXCLUDED_KEYS == keys
    assert {"paths", "tracking", "plots", "resume", "trainer.num_threads", "data.num_workers",
            "trainer.ckpt_path"} <= set(keys)
    base = {"seed": 0, "model": {"lr": 0.1}, "plots": {"enabled": True},
            "trainer": {"num_threads": 2, "max_epochs": 1}, "data": {"num_workers": 0}}
    same = {**base, "plots": {"enabled": False}, "trainer": {"num_threads": 1, "max_epochs": 1},
            "data": {"num_workers": 4}}
    assert config_hash(base) == config_hash(same)
    assert config_hash(base) != config_hash({**base, "model": {"lr": 0.2}})
    for param in ("plots.enabled", "trainer.num_threads", "data.num_workers", "paths.cache",
                  "tracking.uri", "resume"):
        assert _neutral(param), param
    assert not _neutral("model.lr") and not _neutral("trainer.max_epochs")


@dataclass
class FooConfig(Section):
    """A new section, written as docs/ARCHITECTURE.md shows."""

    level: int = 1
    chatty: bool = neutral(False)

    def __post_init__(self) -> None:
        check_int("foo.level", self.level, 0)


@dataclass
class WithFoo(RootConfig):
    """``RootConfig`` with the new field (in the code base: one more field of RootConfig)."""

    foo: FooConfig = field(default_factory=FooConfig)


@pytest.fixture
def schema_with_foo():
    register_configs(get_registry())
    store = ConfigStore.instance()
    store.store(name=SCHEMA_NAME, node=WithFoo)
    yield
    store.store(name=SCHEMA_NAME, node=RootConfig)


def test_a_new_section_is_composed_validated_typed_and_neutral_by_its_dataclass_alone(
        schema_with_foo, tmp_path):
    with initialize_config_module(version_base="1.3", config_module="vpcframe.conf"):
        cfg = compose(config_name="config", overrides=[*QUICK, "foo.level=3", f"paths.outputs={tmp_path}"])
        bad = compose(config_name="config", overrides=[*QUICK, "foo.level=-2"])
    run = load_run(cfg, schema=WithFoo)
    assert isinstance(run.config.foo, FooConfig) and run.config.foo.level == 3
    with pytest.raises(ValueError, match=r"^foo.level must be an integer >= 0, got -2$"):
        load_run(bad, schema=WithFoo)
    assert "foo.chatty" in result_neutral_keys(WithFoo) and "foo.level" not in result_neutral_keys(WithFoo)
