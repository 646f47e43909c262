"""The classical colour-histogram descriptor."""

from __future__ import annotations

import colorsys

import numpy as np
import pytest
import torch

from vpcframe.extractors.colorhist import ColorHistConfig, ColorHistExtractor
from vpcframe.extractors.histogram import rgb_to_hsv


def _descriptor(images: np.ndarray, **cfg) -> np.ndarray:
    extractor = ColorHistExtractor(ColorHistConfig(image_size=images.shape[1], **cfg))
    with torch.inference_mode():
        return extractor.build_descriptor_model()(extractor.preprocess(torch.from_numpy(images))).numpy()


def test_rgb_to_hsv_matches_colorsys():
    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 256, (200, 3)).astype(np.float32) / 255
    rgb[:5] = [[0.5, 0.5, 0.5], [0, 0, 0], [1, 1, 1], [1, 0, 0], [0, 0, 1]]  # greys, primaries
    expected = np.array([colorsys.rgb_to_hsv(*p) for p in rgb])
    got = rgb_to_hsv(torch.from_numpy(rgb).T.reshape(1, 3, 200, 1))[0, :, :, 0].T.numpy()
    assert np.allclose(got, expected, atol=1e-5)


def test_solid_colour_puts_all_mass_in_its_bin():
    red = np.zeros((1, 16, 16, 3), np.uint8)
    red[..., 0] = 255  # H=0, S=1, V=1 -> bins (0, 3, 3) of (8, 4, 4)
    d = _descriptor(red)[0]
    assert d.shape == (128,)
    assert d[0 * 16 + 3 * 4 + 3] == pytest.approx(1.0)
    assert d.sum() == pytest.approx(1.0)


def test_grid_and_norms():
    image = np.zeros((1, 16, 16, 3), np.uint8)
    image[:, :, :8, 2] = 255   # left half blue, right half black
    d = _descriptor(image, color_space="rgb", bins=[2, 2, 2], grid=2, norm="l1")[0]
    cells = d.reshape(4, 8)  # cell-major, row-major cells: (top-left, top-right, bottom-left, ...)
    blue_bin, black_bin = 0 * 4 + 0 * 2 + 1, 0
    assert cells[0, blue_bin] == pytest.approx(0.25) and cells[2, blue_bin] == pytest.approx(0.25)
    assert cells[1, black_bin] == pytest.approx(0.25) and cells[3, black_bin] == pytest.approx(0.25)
    assert d.sum() == pytest.approx(1.0)
    d2 = _descriptor(image, color_space="rgb", bins=[2, 2, 2], grid=2, norm="l2")[0]
    assert np.linalg.norm(d2) == pytest.approx(1.0)
    assert np.allclose(d2 / d2.max(), d / d.max())


def test_descriptors_separate_colours_and_are_deterministic():
    rng = np.random.default_rng(1)
    warm = rng.integers(0, 60, (4, 32, 32, 3)).astype(np.uint8)
    warm[..., 0] += 180
    cool = warm[..., ::-1].copy()
    d = _descriptor(np.concatenate([warm, cool]))
    assert np.array_equal(d, _descriptor(np.concatenate([warm, cool])))
    within = np.abs(d[0] - d[1]).sum()
    across = np.abs(d[0] - d[4]).sum()
    assert within < across


def test_backbone_is_a_small_random_cnn():
    extractor = ColorHistExtractor(ColorHistConfig(backbone_width=8, backbone_stages=3, image_size=32))
    backbone, dim = extractor.build_backbone()
    assert dim == 32
    out = backbone(extractor.preprocess(torch.zeros((2, 32, 32, 3), dtype=torch.uint8)))
    assert out.shape == (2, 32)
    again, _ = extractor.build_backbone()
    assert torch.equal(backbone.features[0][0].weight, again.features[0][0].weight)  # seeded


def test_config_accepts_exactly_the_colour_spaces_and_norms_the_module_implements():
    from vpcframe.extractors import colorhist, histogram

    assert set(colorhist.COLOR_SPACES) == set(histogram.COLOR_CONVERSIONS)
    assert set(colorhist.NORMS) == set(histogram.NORM_ORDERS)
    with pytest.raises(ValueError, match=r"extractor\.color_space"):
        ColorHistConfig(color_space="lab")
