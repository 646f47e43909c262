"""How the extractor plugins are built: a shallow class hierarchy, and a failing
``build_backbone`` reported as the plugin's fault."""

from __future__ import annotations

import inspect

import pytest
import torch

from vpcframe.config.schema import ModelConfig
from vpcframe.discovery.descriptors import FineTunedBackbone
from vpcframe.plugins.calls import PluginCallError, PluginValueError
from vpcframe.plugins.contracts import Extractor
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
    assert levels(resnet18) == ["ResNet18Extractor", "NetworkExtractor", "Extractor"]
    assert len(levels(type("Deeper", (resnet18,), {}))) == MAX_LEVELS + 1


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
