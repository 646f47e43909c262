"""Descriptor extraction hands the model channels-last memory (faster CPU convolutions), with the
same descriptors up to float rounding, and the memory format is part of the cache key."""

from __future__ import annotations

import numpy as np
import torch

from vpcframe.extractors.colorhist import ColorHistConfig, ColorHistExtractor
from vpcframe.extractors.efficientnet import EfficientNetLite0Config, EfficientNetLite0Extractor
from vpcframe.extractors.preprocess import normalize_images
from vpcframe.features import cache
from vpcframe.features.extract import extract_descriptors


class _RecordingColorHist(ColorHistExtractor):
    """Records the memory format of every batch its descriptor model receives; its
    ``preprocess`` returns contiguous NCHW, as a plugin's own might."""

    def __init__(self, config):
        super().__init__(config)
        self.layouts: list[str] = []

    def preprocess(self, images):
        return normalize_images(images, self.input_size, self.mean, self.std)

    def build_descriptor_model(self):
        inner = super().build_descriptor_model()
        layouts = self.layouts

        class Recorder(torch.nn.Module):
            def forward(self, x):
                layouts.append("channels_last" if x.is_contiguous(memory_format=torch.channels_last)
                               and not x.is_contiguous() else "contiguous")
                return inner(x)

        return Recorder()


def _images(n: int, size: int) -> np.ndarray:
    return np.random.default_rng(0).integers(0, 256, (n, size, size, 3), dtype=np.uint8)


def test_the_model_gets_channels_last_memory_unless_asked_otherwise():
    extractor = _RecordingColorHist(ColorHistConfig(image_size=16))
    images = _images(10, 16)
    fast = extract_descriptors(extractor, images, batch_size=4, progress=False)
    assert extractor.layouts == ["channels_last"] * 3
    extractor.layouts.clear()
    plain = extract_descriptors(extractor, images, batch_size=4, progress=False, channels_last=False)
    assert extractor.layouts == ["contiguous"] * 3
    np.testing.assert_array_equal(fast, plain)  # histograms: exactly the same counts


def test_efficientnet_descriptors_agree_with_an_nchw_forward_pass_to_float_rounding():
    extractor = EfficientNetLite0Extractor(EfficientNetLite0Config(image_size=64))
    images = _images(6, 64)
    fast = extract_descriptors(extractor, images, batch_size=4, progress=False)
    model = extractor.build_descriptor_model()
    with torch.inference_mode():
        x = extractor.preprocess(torch.from_numpy(images))
        assert x.is_contiguous(memory_format=torch.channels_last)  # laid out so in one pass
        nchw = model(x.contiguous()).numpy()
    assert fast.shape == (6, 1280)
    np.testing.assert_allclose(fast, nchw, rtol=1e-3, atol=1e-4)


def test_the_memory_format_is_part_of_the_feature_cache_key(session_factory, monkeypatch):
    extractor = ColorHistExtractor(ColorHistConfig(image_size=16))
    session = session_factory(n=4, size=16)
    key, inputs = cache.cache_key(extractor, session)
    assert inputs["input_memory_format"] == "channels_last"
    monkeypatch.setattr(cache, "INPUT_MEMORY_FORMAT", "contiguous")
    other, other_inputs = cache.cache_key(extractor, session)
    assert other_inputs["input_memory_format"] == "contiguous" and other != key
