"""The offline EfficientNet-Lite0 weights are real ImageNet weights: Chelsea is a cat."""

from __future__ import annotations

import pytest
import torch

from vpcframe.extractors.efficientnet import EfficientNetLite0Config, EfficientNetLite0Extractor

skimage_data = pytest.importorskip("skimage.data")

CAT_CLASSES = set(range(281, 286))  # tabby, tiger cat, Persian, Siamese, Egyptian cat


@pytest.mark.parametrize("size", [224, 128])
def test_chelsea_is_a_cat_in_the_top5(size):
    extractor = EfficientNetLite0Extractor(EfficientNetLite0Config(image_size=size))
    image = torch.from_numpy(skimage_data.chelsea().copy())[None]  # (1, 300, 451, 3) uint8
    x = extractor.preprocess(image)  # resized to size × size
    assert x.shape == (1, 3, size, size)
    with torch.inference_mode():
        logits = extractor.build_imagenet_classifier()(x)
    assert logits.shape == (1, 1000)
    top5 = set(logits[0].topk(5).indices.tolist())
    assert top5 & CAT_CLASSES, f"top-5 {sorted(top5)} has no cat class"


def test_descriptor_is_the_pooled_input_of_the_classifier():
    extractor = EfficientNetLite0Extractor(EfficientNetLite0Config())
    x = extractor.preprocess(torch.from_numpy(skimage_data.coffee().copy())[None])
    classifier = extractor.build_imagenet_classifier()
    with torch.inference_mode():
        descriptor = extractor.build_descriptor_model()(x)
        logits = classifier(x)
        assert descriptor.shape == (1, 1280)
        assert torch.allclose(classifier._fc(descriptor), logits, atol=1e-4)
