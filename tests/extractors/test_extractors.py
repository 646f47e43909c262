"""Every extractor plugin: registry loading, config validation, descriptor and backbone shapes."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
import torch

from vpcframe.extractors.alexnet import AlexNetConfig, AlexNetExtractor
from vpcframe.extractors.colorhist import ColorHistConfig, ColorHistExtractor
from vpcframe.extractors.efficientnet import EfficientNetLite0Config, EfficientNetLite0Extractor
from vpcframe.extractors.resnet import ResNet18Extractor, ResNet50Extractor, ResNetConfig
from vpcframe.plugins.contracts import Extractor
from vpcframe.plugins.registry import get_registry

# name -> (config overrides usable offline, descriptor dim, backbone dim, default image size)
CASES = {
    "efficientnet_lite0": ({}, 1280, 1280, 128),  # real offline ImageNet weights
    "alexnet": ({"weights": "none"}, 4096, 4096, 224),
    "resnet18": ({"weights": "none"}, 512, 512, 224),
    "resnet50": ({"weights": "none"}, 2048, 2048, 224),
    "colorhist": ({}, 128, 128, 64),
}


def _create(name: str, **overrides):
    return get_registry().create("extractor", {"name": name, **CASES[name][0], **overrides})


@pytest.mark.parametrize("name", sorted(CASES))
def test_registry_builds_each_extractor_with_default_config(name):
    cls = get_registry().load("extractor", name)
    assert issubclass(cls, Extractor)
    config = cls.config_class()
    assert config.image_size == CASES[name][3]
    extractor = _create(name)
    assert isinstance(extractor, cls)
    assert extractor.input_size == CASES[name][3]
    assert extractor.descriptor_dim == CASES[name][1]


@pytest.mark.parametrize("name", sorted(CASES))
def test_descriptor_and_backbone_shapes(name):
    _, dim, feat, _ = CASES[name]
    # Small inputs keep the test fast; every architecture accepts 64².
    extractor = _create(name, image_size=64)
    images = torch.from_numpy(np.random.default_rng(0).integers(0, 256, (3, 64, 64, 3), dtype=np.uint8))
    x = extractor.preprocess(images)
    assert x.shape == (3, 3, 64, 64) and x.dtype == torch.float32
    model = extractor.build_descriptor_model()
    assert not model.training
    with torch.inference_mode():
        y = model(x)
    assert y.shape == (3, dim) and y.dtype == torch.float32
    assert torch.isfinite(y).all()

    backbone, f = extractor.build_backbone()
    assert f == feat
    assert backbone.training
    z = backbone(x)
    assert z.shape == (3, f) and z.dtype == torch.float32
    z.sum().backward()  # trainable end to end
    names = [n for n, p in backbone.named_parameters() if p.grad is not None]
    assert names, "no parameter received a gradient"
    # Every documented freeze prefix names real parameters, in forward order.
    groups = extractor.layer_groups()
    assert groups and all(g.endswith(".") for g in groups)
    all_names = [n for n, _ in backbone.named_parameters()]
    first_index = [next(i for i, n in enumerate(all_names) if n.startswith(g)) for g in groups]
    assert first_index == sorted(first_index)


def test_backbone_of_torchvision_models_keeps_torchvision_names():
    alex, _ = _create("alexnet").build_backbone()
    names = {n for n, _ in alex.named_parameters()}
    assert {"features.0.weight", "classifier.1.weight", "classifier.4.weight"} <= names
    assert not any(n.startswith("classifier.6") for n in names)  # no ImageNet head
    res, _ = _create("resnet18").build_backbone()
    names = {n for n, _ in res.named_parameters()}
    assert "layer4.1.conv2.weight" in names and not any(n.startswith("fc.") for n in names)


def test_weights_none_is_seeded_and_leaves_global_rng_alone():
    torch.manual_seed(123)
    expected_next = torch.rand(1)
    torch.manual_seed(123)
    a = _create("resnet18", init_seed=5).build_descriptor_model()
    assert torch.equal(torch.rand(1), expected_next)  # building did not consume the global RNG
    b = _create("resnet18", init_seed=5).build_descriptor_model()
    c = _create("resnet18", init_seed=6).build_descriptor_model()
    wa, wb, wc = (m.conv1.weight for m in (a, b, c))
    assert torch.equal(wa, wb) and not torch.equal(wa, wc)


def test_preprocess_resizes_to_input_size():
    extractor = _create("colorhist", image_size=48)
    x = extractor.preprocess(torch.zeros((2, 100, 80, 3), dtype=torch.uint8))
    assert x.shape == (2, 3, 48, 48)


@pytest.mark.parametrize(
    ("cls", "kwargs", "key"),
    [
        (AlexNetConfig, {"weights": "pretrained"}, "extractor.weights"),
        (AlexNetConfig, {"image_size": 32}, "extractor.image_size"),
        (AlexNetConfig, {"fc6_relu": "yes"}, "extractor.fc6_relu"),
        (AlexNetConfig, {"weights": "path"}, "extractor.weights_path"),
        (AlexNetConfig, {"weights_path": "/x.pth"}, "extractor.weights_path"),
        (AlexNetConfig, {"download": 1}, "extractor.download"),
        (ResNetConfig, {"image_size": 0}, "extractor.image_size"),
        (ResNetConfig, {"init_seed": -1}, "extractor.init_seed"),
        (EfficientNetLite0Config, {"dropout": 1.0}, "extractor.dropout"),
        (EfficientNetLite0Config, {"drop_connect": -0.1}, "extractor.drop_connect"),
        (EfficientNetLite0Config, {"image_size": 4096}, "extractor.image_size"),
        (ColorHistConfig, {"bins": [8, 4]}, "extractor.bins"),
        (ColorHistConfig, {"bins": [8, 0, 4]}, "extractor.bins"),
        (ColorHistConfig, {"grid": 0}, "extractor.grid"),
        (ColorHistConfig, {"norm": "l3"}, "extractor.norm"),
        (ColorHistConfig, {"color_space": "lab"}, "extractor.color_space"),
        (ColorHistConfig, {"image_size": 8}, "extractor.image_size"),
        (ColorHistConfig, {"bins": [64, 64, 64]}, "extractor.bins"),
    ],
)
def test_invalid_config_raises_naming_the_key(cls, kwargs, key):
    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        cls(**kwargs)


def test_invalid_value_through_the_registry_is_a_value_error():
    with pytest.raises(ValueError, match=r"extractor\.image_size"):
        get_registry().create("extractor", {"name": "alexnet", "image_size": 16})


def test_missing_weights_file_fails_at_construction(tmp_path):
    missing = tmp_path / "nope.pth"
    with pytest.raises(FileNotFoundError, match=r"extractor\.weights_path"):
        AlexNetExtractor(AlexNetConfig(weights="path", weights_path=str(missing)))


def test_extractors_pickle_without_their_loaded_weights():
    extractor = EfficientNetLite0Extractor(EfficientNetLite0Config())
    extractor.ensure_weights()
    assert extractor._state_memo is not None
    clone = pickle.loads(pickle.dumps(extractor))
    assert clone._state_memo is None
    assert clone.fingerprint() == extractor.fingerprint()


def test_fingerprint_tracks_preprocessing_and_descriptor_options():
    base = AlexNetExtractor(AlexNetConfig(weights="none")).fingerprint()
    assert AlexNetExtractor(AlexNetConfig(weights="none")).fingerprint() == base
    assert AlexNetExtractor(AlexNetConfig(weights="none", fc6_relu=False)).fingerprint() != base
    assert AlexNetExtractor(AlexNetConfig(weights="none", image_size=160)).fingerprint() != base
    assert AlexNetExtractor(AlexNetConfig(weights="none", init_seed=1)).fingerprint() != base
    tv = AlexNetExtractor(AlexNetConfig()).fingerprint()  # no download needed to fingerprint
    assert tv["weights"]["file"] == "alexnet-owt-7be5be79.pth"
    assert ResNet18Extractor(ResNetConfig()).fingerprint()["weights"]["file"].startswith("resnet18-")
    assert ResNet50Extractor(ResNetConfig()).fingerprint()["weights"]["file"].startswith("resnet50-")
    h1 = ColorHistExtractor(ColorHistConfig()).fingerprint()
    assert ColorHistExtractor(ColorHistConfig(grid=2)).fingerprint() != h1
    # Backbone-only options do not change the descriptors, hence not the key.
    assert ColorHistExtractor(ColorHistConfig(backbone_width=8)).fingerprint() == h1
