"""How the extractor plugins are built: shallow class and config hierarchies, one import
direction between their modules, and a failing ``build_backbone`` reported as the plugin's
fault."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import pytest
import torch

from vpcframe.config.check import check_overrides
from vpcframe.config.schema import ModelConfig
from vpcframe.discovery.descriptors import FineTunedBackbone
from vpcframe.plugins.calls import PluginCallError, PluginValueError
from vpcframe.plugins.contracts import Extractor, PluginConfig
from vpcframe.plugins.keys import UnknownPluginKeyError
from vpcframe.plugins.registry import get_registry
from vpcframe.stages.finetune import build_classifier

BUILT_IN = {"alexnet", "colorhist", "efficientnet_lite0", "resnet18", "resnet50"}
MAX_LEVELS = 3


def levels(cls: type) -> list[str]:
    """The classes from ``cls`` up to the :class:`Extractor` contract, both included."""
    return [c.__qualname__ for c in inspect.getmro(cls) if issubclass(c, Extractor)]


def test_every_registered_extractor_is_at_most_three_levels_from_the_contract():
    registry = get_registry(refresh=True)
    names = registry.names("extractor")
    assert BUILT_IN <= set(names)
    depths = {name: levels(registry.load("extractor", name)) for name in names}
    too_deep = {name: chain for name, chain in depths.items() if len(chain) > MAX_LEVELS}
    assert not too_deep, f"extractor classes more than {MAX_LEVELS} levels deep: {too_deep}"
    # The measure counts what it should: a subclass of a built-in is one level deeper.
    resnet18 = registry.load("extractor", "resnet18")
    assert levels(resnet18) == ["ResNet18Extractor", "TorchExtractor", "Extractor"]
    assert len(levels(type("Deeper", (resnet18,), {}))) == MAX_LEVELS + 1
    # One base for all built-ins: the CNNs and colorhist share it.
    assert {levels(registry.load("extractor", name))[1] for name in BUILT_IN} == {"TorchExtractor"}


def config_levels(cls: type) -> list[str]:
    """The config classes from ``cls`` up to :class:`PluginConfig`, both included."""
    return [c.__qualname__ for c in inspect.getmro(cls) if issubclass(c, PluginConfig)]


def test_every_extractor_config_is_at_most_three_levels_from_plugin_config():
    registry = get_registry(refresh=True)
    chains = {name: config_levels(registry.load("extractor", name).config_class)
              for name in registry.names("extractor")}
    too_deep = {name: chain for name, chain in chains.items() if len(chain) > MAX_LEVELS}
    assert not too_deep, f"extractor configs more than {MAX_LEVELS} levels deep: {too_deep}"
    assert chains["resnet18"] == ["ResNetConfig", "ExtractorConfig", "PluginConfig"]
    assert chains["colorhist"] == ["ColorHistConfig", "PluginConfig"]


EXTRACTORS = Path(__file__).resolve().parents[2] / "vpcframe" / "extractors"


def imported_extractor_modules(path: Path) -> set[str]:
    """The ``vpcframe.extractors.*`` modules ``path`` imports, at any depth of its code."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("vpcframe.extractors."):
            found.add(node.module.rsplit(".", 1)[1])
    return found


def test_extractor_modules_import_each_other_without_a_cycle():
    graph = {p.stem: imported_extractor_modules(p) for p in EXTRACTORS.glob("*.py")}
    assert "colorhist" in graph["histogram"] or "histogram" in graph["colorhist"]  # the pair is seen

    def reaches(start: str, goal: str, seen: set[str]) -> bool:
        return any(m == goal or (m not in seen and reaches(m, goal, seen | {m}))
                   for m in graph.get(start, ()))

    cycles = sorted(m for m in graph if reaches(m, m, {m}))
    assert not cycles, f"import cycles among vpcframe/extractors modules through {cycles}: {graph}"


def test_colorhist_has_no_weights_and_says_so_in_one_line():
    check_overrides(["extractor=colorhist", "extractor.grid=2"])
    for override in ("extractor.weights=none", "extractor.weights=imagenet", "+extractor.weights_path=/x"):
        with pytest.raises(UnknownPluginKeyError) as refused:
            check_overrides(["extractor=colorhist", override])
        message = str(refused.value)
        key = override.lstrip("+").split("=")[0]
        assert message.startswith(f"{key}: ") and "extractor plugin 'colorhist'" in message
        valid = message.split("valid keys: ")[1]
        assert "\n" not in message and "color_space" in valid and "weights" not in valid
    # Built from a composed section (a key in a yaml), the registry refuses it the same way.
    with pytest.raises(UnknownPluginKeyError, match=r"^extractor\.weights: 'weights' is not a parameter"):
        get_registry().create("extractor", {"name": "colorhist", "weights": "none"})
    # The same key is still valid for a CNN.
    check_overrides(["extractor=resnet18", "extractor.weights=none"])


BROKEN = '''
from vpcframe.extractors.colorhist import ColorHistExtractor

class NoBackbone(ColorHistExtractor):
    def build_backbone(self):
        if self.config.backbone_width == 3:
            raise ValueError("extractor.backbone_width=3 is not supported")
        raise RuntimeError("the trunk\\nis missing")
'''


def test_an_exception_in_build_backbone_names_the_plugin_and_its_distribution(plugin_dist):
    plugin_dist("bad-backbone", "0.3", {"vpcframe.extractors": {"no_backbone": "bad_bb_mod:NoBackbone"}},
                {"bad_bb_mod": BROKEN})
    extractor = get_registry().create("extractor", {"name": "no_backbone", "image_size": 16})
    expected = (r"^extractor plugin 'no_backbone' \(bad-backbone==0\.3\) failed in build_backbone\(\): "
                r"RuntimeError: the trunk is missing$")
    with pytest.raises(PluginCallError, match=expected) as fit:
        build_classifier(extractor, 4, ModelConfig(), augment=False)
    assert isinstance(fit.value.__cause__, RuntimeError)
    assert (fit.value.kind, fit.value.name, fit.value.distribution) == (
        "extractor", "no_backbone", "bad-backbone==0.3")
    # The descriptors of a fine-tuned checkpoint build the same backbone: the same report.
    with pytest.raises(PluginCallError, match=expected):
        FineTunedBackbone(extractor, {"w": torch.zeros(1)})
    # Bad input the plugin rejects stays a ValueError.
    picky = get_registry().create("extractor", {"name": "no_backbone", "image_size": 16,
                                                "backbone_width": 3})
    with pytest.raises(PluginValueError, match=r"extractor\.backbone_width=3 is not supported$"):
        build_classifier(picky, 4, ModelConfig(), augment=False)


def test_a_working_backbone_is_built_as_before():
    extractor = get_registry().create("extractor", {"name": "colorhist", "image_size": 16,
                                                    "backbone_width": 4, "backbone_stages": 2})
    model = build_classifier(extractor, 5, ModelConfig(), augment=False)
    backbone, width = extractor.build_backbone()
    assert width == 8
    assert [k for k in model.state_dict() if k.startswith("backbone.")] == [
        f"backbone.{k}" for k in backbone.state_dict()]
