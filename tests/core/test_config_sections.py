"""Every core config section checks itself on construction (``__post_init__``), with the
command-line key in a one-line message, and a bad override of a composed config fails in
``load_run`` with that message before any data is generated or loaded."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest
from omegaconf import OmegaConf

from vpcframe.config.schema import (
    DataConfig,
    DiscoveryConfig,
    GroundTruthConfig,
    ModelConfig,
    PathsConfig,
    PlotsConfig,
    RootConfig,
    TrackingConfig,
    TrainerConfig,
)
from vpcframe.groundtruth import match_to_training
from vpcframe.types import Poses

SECTIONS = {"gt": GroundTruthConfig, "data": DataConfig, "model": ModelConfig,
            "trainer": TrainerConfig, "discovery": DiscoveryConfig, "plots": PlotsConfig,
            "tracking": TrackingConfig, "paths": PathsConfig}

# (section, field, bad value, the message's start after "<section>.<field> ")
BAD = [
    ("gt", "max_heading_deg", 180.5, "must be a finite number in [0, 180], got 180.5"),
    ("gt", "max_heading_deg", -1.0, "must be a finite number in [0, 180], got -1.0"),
    ("gt", "max_distance_m", 0.0, "must be a finite number > 0, got 0.0"),
    ("data", "batch_size", 0, "must be an integer >= 1, got 0"),
    ("data", "eval_batch_size", 2.5, "must be an integer >= 1, got 2.5"),
    ("data", "feature_batch_size", 0, "must be an integer >= 1, got 0"),
    ("data", "num_workers", -1, "must be an integer >= 0, got -1"),
    ("data", "val_fraction", 1.0, "must be a finite number in [0, 1), got 1.0"),
    ("data", "augment", 1, "must be true or false, got 1"),
    ("model", "optimizer", "lbfgs", "must be one of 'adamw', 'adam', 'sgd', got 'lbfgs'"),
    ("model", "scheduler", "poly", "must be one of 'cosine', 'step', 'none', got 'poly'"),
    ("model", "lr", 0.0, "must be a finite number > 0, got 0.0"),
    ("model", "momentum", 1.0, "must be a finite number in [0, 1), got 1.0"),
    ("model", "label_smoothing", 1.0, "must be a finite number in [0, 1), got 1.0"),
    ("model", "gamma", 0.0, "must be a finite number in (0, 1], got 0.0"),
    ("model", "step_size_epochs", 0, "must be an integer >= 1, got 0"),
    ("model", "frozen", [""], "must be a list of non-empty parameter-name prefixes, got ['']"),
    ("trainer", "max_epochs", 0, "must be an integer >= 1, got 0"),
    ("trainer", "limit_train_batches", 1.5, "must be a finite number in (0, 1], got 1.5"),
    ("trainer", "log_every_n_steps", 0, "must be an integer >= 1, got 0"),
    ("trainer", "gradient_clip_val", -1.0, "must be a finite number >= 0, got -1.0"),
    ("trainer", "num_threads", 0, "must be null or an integer >= 1, got 0"),
    ("trainer", "checkpoint_every_n_steps", 0, "must be null or an integer >= 1, got 0"),
    ("trainer", "ckpt_path", "absent.ckpt", "must be 'auto' or an existing checkpoint file"),
    ("discovery", "rounds", 0, "must be an integer >= 1, got 0"),
    ("discovery", "warm_start", "yes", "must be true or false, got 'yes'"),
    ("plots", "gallery_classes", 0, "must be an integer >= 1, got 0"),
    ("tracking", "experiment", " ", "must be a non-empty string, got ' '"),
    ("tracking", "skip_completed", "yes", "must be true or false, got 'yes'"),
    ("paths", "outputs", " ", "must be a folder path, got ' '"),
]


def _id(case) -> str:
    return f"{case[0]}.{case[1]}={case[2]!r}"


def test_every_section_is_listed_and_its_defaults_are_valid():
    """Hydra builds the root config (and its default factories) with the defaults."""
    root = {f.name for f in dataclasses.fields(RootConfig)}
    assert set(SECTIONS) <= root
    assert {section for section, *_ in BAD} == set(SECTIONS)
    for cls in SECTIONS.values():
        cls()
    OmegaConf.structured(RootConfig)  # builds each section with its default factory


@pytest.mark.parametrize("section, key, value, message", BAD, ids=map(_id, BAD))
def test_a_section_rejects_a_bad_value_on_construction(section, key, value, message):
    with pytest.raises(ValueError) as info:
        SECTIONS[section](**{key: value})
    text = str(info.value)
    assert text.startswith(f"{section}.{key} {message}") and "\n" not in text


#: Sections whose defaults interpolate other sections (``${paths.outputs}``): built alone they
#: cannot resolve; the composed test below builds them in the whole config.
_ALONE = [case for case in BAD[::3] if case[0] not in ("tracking", "paths")]


@pytest.mark.parametrize("section, key, value, message", _ALONE, ids=map(_id, _ALONE))
def test_the_check_runs_on_the_merged_values_when_hydra_builds_the_section(section, key, value,
                                                                          message):
    cls = SECTIONS[section]
    node = OmegaConf.merge(OmegaConf.structured(cls), {key: value})  # no check before to_object
    with pytest.raises(ValueError, match=re.escape(f"{section}.{key} {message}")):
        OmegaConf.to_object(node)


def test_ground_truth_bounds_have_one_rule_for_the_config_and_the_matcher():
    p = Poses(np.array([0]), np.array([[0.0, 0.0]]), np.array([0.0]))
    for bounds, key in [((200.0, 18.0), "gt.max_heading_deg"), ((20.0, 0.0), "gt.max_distance_m"),
                        ((-1.0, 18.0), "gt.max_heading_deg")]:
        with pytest.raises(ValueError) as from_config:
            GroundTruthConfig(*bounds)
        with pytest.raises(ValueError) as from_matcher:
            match_to_training(p, p, *bounds)
        assert str(from_config.value) == str(from_matcher.value)
        assert str(from_config.value).startswith(f"{key} must be")
    assert match_to_training(p, p, 180.0, 1e-6).tolist() == [0]  # both ends allowed


@pytest.fixture(scope="module")
def compose_parts():
    from hydra import compose, initialize_config_module

    from vpcframe.config.run import load_run as build_parts
    from vpcframe.config.store import register_configs
    from vpcframe.plugins.registry import get_registry

    register_configs(get_registry())

    def parts(overrides):
        with initialize_config_module(version_base="1.3", config_module="vpcframe.conf"):
            return build_parts(compose(config_name="config", overrides=overrides))

    return parts


def _typed_like_the_field(case) -> bool:
    """A value OmegaConf takes for the field as it is (it converts or refuses other types at
    composition, see tests/core/test_config.py), so the section's own check must catch it."""
    section, key, value, _ = case
    default = getattr(SECTIONS[section](), key)
    if key == "ckpt_path" or isinstance(default, bool):
        return False
    return type(value) is type(default) or (default is None and isinstance(value, (int, float)))


COMPOSED = [case for case in BAD if _typed_like_the_field(case)]


@pytest.mark.parametrize("section, key, value, message", COMPOSED, ids=map(_id, COMPOSED))
def test_a_bad_override_fails_in_build_parts_with_one_line_before_any_work(
        compose_parts, tmp_path, section, key, value, message):
    value_text = value if not isinstance(value, str) else f"'{value}'"
    overrides = ["extractor=colorhist", f"paths.outputs={tmp_path}", f"{section}.{key}={value_text}"]
    if section == "discovery":
        overrides.append("strategy=location_appearance")  # rounds > 1 is fine with features
    with pytest.raises(ValueError) as info:
        compose_parts(overrides)
    text = str(info.value)
    assert text.startswith(f"{section}.{key} {message}") and "\n" not in text, text
    assert not any(tmp_path.iterdir())  # nothing generated, cached or loaded


_SEEN: list[int] = []


@dataclasses.dataclass
class _Recorder:
    """Records the value each construction's ``__post_init__`` saw."""

    name: str = ""
    value: int = 1

    def __post_init__(self) -> None:
        _SEEN.append(self.value)


def test_sections_and_plugin_configs_are_checked_once_with_the_final_values():
    """Hydra's ``OmegaConf.structured`` does not construct the dataclass; ``to_object`` does,
    once, with the merged values: the check never sees a default that was overridden."""
    from vpcframe.config.run import section as _section
    from vpcframe.plugins.contracts import Strategy
    from vpcframe.plugins.registry import to_plugin_config

    class RecordingStrategy(Strategy):
        config_class = _Recorder

        def partition(self, poses, features, seed):
            raise NotImplementedError

    _SEEN.clear()
    section = _section(OmegaConf.create({"sec": {"value": 7}}), "sec", _Recorder)
    assert (section.value, _SEEN) == (7, [7])
    _SEEN.clear()
    config = to_plugin_config(RecordingStrategy, OmegaConf.create({"name": "rec", "value": 5}),
                              prefix="strategy")
    assert (config.value, _SEEN) == (5, [5])
