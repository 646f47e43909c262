"""AlexNet's descriptor is fc6, computed here by hand from a state dict written by the test."""

from __future__ import annotations

import pytest
import torch
import torchvision

from vpcframe.extractors.alexnet import AlexNetConfig, AlexNetExtractor


@pytest.fixture(scope="module")
def alexnet_file(tmp_path_factory):
    torch.manual_seed(21)
    state = torchvision.models.alexnet(weights=None).state_dict()
    path = tmp_path_factory.mktemp("alexnet") / "alexnet.pth"
    torch.save(state, path)
    return path, state


@pytest.mark.parametrize("relu", [True, False])
def test_fc6_equals_first_classifier_linear_by_hand(alexnet_file, relu):
    path, state = alexnet_file
    extractor = AlexNetExtractor(
        AlexNetConfig(weights="path", weights_path=str(path), image_size=128, fc6_relu=relu)
    )
    images = torch.randint(0, 256, (4, 128, 128, 3), dtype=torch.uint8,
                           generator=torch.Generator().manual_seed(0))
    x = extractor.preprocess(images)
    with torch.inference_mode():
        got = extractor.build_descriptor_model()(x)

        conv = torchvision.models.alexnet(weights=None)
        conv.load_state_dict(state)
        conv.eval()
        pooled = torch.flatten(conv.avgpool(conv.features(x)), 1)  # (4, 9216)
        fc6 = pooled @ state["classifier.1.weight"].T + state["classifier.1.bias"]
        expected = fc6.clamp_min(0) if relu else fc6

    assert got.shape == (4, 4096)
    assert torch.allclose(got, expected, rtol=1e-4, atol=1e-5)
    if relu:
        assert (got >= 0).all()
    else:
        assert (got < 0).any()  # the raw linear output, not rectified


def test_backbone_ends_at_fc7(alexnet_file):
    path, state = alexnet_file
    extractor = AlexNetExtractor(AlexNetConfig(weights="path", weights_path=str(path), image_size=96))
    backbone, dim = extractor.build_backbone()
    backbone.eval()
    x = extractor.preprocess(torch.randint(0, 256, (2, 96, 96, 3), dtype=torch.uint8))
    with torch.inference_mode():
        fc6 = extractor.build_descriptor_model()(x)
        fc7 = (fc6 @ state["classifier.4.weight"].T + state["classifier.4.bias"]).clamp_min(0)
        assert torch.allclose(backbone(x), fc7, rtol=1e-4, atol=1e-5)
    assert dim == 4096
