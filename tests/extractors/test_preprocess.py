"""Preprocessing: uint8 HWC → normalised float NCHW."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from vpcframe.extractors.preprocess import (
    IMAGENET_MEAN,
    IMAGENET_STD,
    denormalize_images,
    normalize_images,
)


def test_normalisation_values_and_layout():
    images = torch.zeros((2, 4, 4, 3), dtype=torch.uint8)
    images[0, 1, 2] = torch.tensor([255, 0, 128], dtype=torch.uint8)
    x = normalize_images(images, 4)
    assert x.shape == (2, 3, 4, 4) and x.dtype == torch.float32 and x.is_contiguous()
    for c, value in enumerate((255, 0, 128)):
        expected = (value / 255 - IMAGENET_MEAN[c]) / IMAGENET_STD[c]
        assert x[0, c, 1, 2].item() == pytest.approx(expected, abs=1e-6)
    assert x[1, 0, 0, 0].item() == pytest.approx(-IMAGENET_MEAN[0] / IMAGENET_STD[0], abs=1e-6)


@pytest.mark.parametrize("height,width", [(8, 8), (12, 20)], ids=["same-size", "resized"])
def test_channels_last_output_has_the_same_values_in_nhwc_memory(height, width):
    images = torch.from_numpy(np.random.default_rng(1).integers(0, 256, (3, height, width, 3),
                                                                  dtype=np.uint8))
    plain = normalize_images(images, 8)
    fast = normalize_images(images, 8, channels_last=True)
    assert fast.shape == plain.shape == (3, 3, 8, 8)
    assert fast.is_contiguous(memory_format=torch.channels_last) and not fast.is_contiguous()
    assert torch.allclose(fast, plain, atol=1e-5)
    if (height, width) == (8, 8):
        assert torch.equal(fast, plain)  # no resize: exactly the same arithmetic


def test_cnn_extractors_preprocess_to_channels_last():
    from vpcframe.extractors.resnet import ResNet18Extractor, ResNetConfig

    extractor = ResNet18Extractor(ResNetConfig(weights="none", image_size=32))
    x = extractor.preprocess(torch.zeros((2, 32, 32, 3), dtype=torch.uint8))
    assert x.is_contiguous(memory_format=torch.channels_last)


def test_resize_only_when_needed_and_round_trip():
    rng = np.random.default_rng(0)
    images = torch.from_numpy(rng.integers(0, 256, (1, 8, 8, 3), dtype=np.uint8))
    same = normalize_images(images, 8)
    back = denormalize_images(same)
    assert torch.allclose(back * 255, images.permute(0, 3, 1, 2).float(), atol=1e-3)
    flat = torch.full((1, 20, 10, 3), 77, dtype=torch.uint8)  # constant image stays constant
    resized = normalize_images(flat, 6)
    assert resized.shape == (1, 3, 6, 6)
    uniform = normalize_images(torch.full((1, 6, 6, 3), 77, dtype=torch.uint8), 6)
    assert torch.allclose(resized, uniform, atol=1e-5)


@pytest.mark.parametrize("bad", [torch.zeros((2, 4, 4, 3)), torch.zeros((4, 4, 3), dtype=torch.uint8),
                                 torch.zeros((2, 3, 4, 4), dtype=torch.uint8)])
def test_rejects_other_layouts(bad):
    with pytest.raises(ValueError, match=r"\(B, H, W, 3\) uint8"):
        normalize_images(bad, 4)


def test_accepts_numpy():
    x = normalize_images(np.zeros((1, 4, 4, 3), np.uint8), 4)
    assert isinstance(x, torch.Tensor) and x.shape == (1, 3, 4, 4)
