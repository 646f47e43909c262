"""ONNX Runtime runs the forward passes without gradients when it pays: the same logits and
descriptors as torch (to float rounding), torch when it cannot, an error when it was required."""

from __future__ import annotations

import logging

import numpy as np
import pytest
import torch
from torch import nn

from vpcframe.config.schema import ModelConfig, TrainerConfig
from vpcframe.extractors.efficientnet import EfficientNetLite0Config, EfficientNetLite0Extractor
from vpcframe.features import engine as engines
from vpcframe.features.extract import extract_descriptors
from vpcframe.stages.evaluate import predict_test_logits
from vpcframe.stages.finetune import build_classifier
from vpcframe.training.data import PlaceDataModule

pytest.importorskip("onnxruntime")
CPU = torch.device("cpu")


def _lite0(size: int = 64) -> EfficientNetLite0Extractor:
    return EfficientNetLite0Extractor(EfficientNetLite0Config(weights="none", image_size=size))


def _images(n: int, size: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 256, (n, size, size, 3), dtype=np.uint8)


class _NumpyInTheMiddle(nn.Module):
    """Not exportable: the traced graph would freeze a numpy round trip (tracer error)."""

    def __init__(self) -> None:
        super().__init__()
        self.conv = nn.Conv2d(3, 2, 3)

    def forward(self, x):
        y = self.conv(x).mean(dim=(2, 3))
        if float(y.sum()) > -1e9:  # data-dependent Python control flow
            return torch.from_numpy(y.detach().numpy() * 2.0)
        return y


def test_auto_picks_onnxruntime_only_where_it_pays():
    conv = nn.Sequential(nn.Conv2d(3, 2, 3), nn.Flatten())
    many = engines.AUTO_MIN_IMAGES
    assert engines.resolve_engine("auto", conv, many, CPU) == "onnxruntime"
    assert engines.resolve_engine("auto", conv, many - 1, CPU) == "torch"  # export costs more
    assert engines.resolve_engine("auto", nn.Linear(3, 2), many, CPU) == "torch"  # not a CNN
    assert engines.resolve_engine("auto", conv, many, CPU, "bf16-mixed") == "torch"
    assert engines.resolve_engine("torch", conv, many, CPU) == "torch"
    with pytest.raises(ValueError, match="trainer.inference_engine must be one of"):
        engines.resolve_engine("tensorrt", conv, many, CPU)


def test_classifier_logits_agree_and_the_model_stays_in_eval_mode():
    model = build_classifier(_lite0(), 7, ModelConfig(), augment=False).eval()
    images = torch.from_numpy(_images(6, 64))
    network = model.network()
    x = model.network_input(images)
    forward = engines.inference_forward(network, x, "onnxruntime", 6, CPU)
    assert forward.engine == "onnxruntime"
    # The exporter restores the mode it found; a fresh container must not put BN/dropout back
    # into training mode (that gave batch statistics and dropout in the logits).
    assert not any(m.training for m in model.modules())
    with torch.inference_mode():
        want = model(images)
    torch.testing.assert_close(forward.run(x), want, rtol=1e-4, atol=1e-4)
    other = torch.from_numpy(_images(3, 64, seed=1))  # another batch size than the example
    with torch.inference_mode():
        torch.testing.assert_close(forward.run(model.network_input(other)), model(other),
                                   rtol=1e-4, atol=1e-4)


def test_predict_test_logits_with_either_engine_scores_the_same():
    model = build_classifier(_lite0(), 5, ModelConfig(), augment=False)
    images, labels = _images(37, 64), np.zeros(37, dtype=np.int64)
    dm = PlaceDataModule(images, labels, images, labels, batch_size=8, eval_batch_size=16,
                         val_fraction=0.0, seed=0)
    dm.setup("test")
    got = {e: predict_test_logits(model, dm, TrainerConfig(inference_engine=e))
           for e in ("torch", "onnxruntime")}
    assert model.training  # left as found
    np.testing.assert_allclose(got["onnxruntime"], got["torch"], rtol=1e-4, atol=1e-4)
    assert (got["onnxruntime"].argmax(1) == got["torch"].argmax(1)).all()


def test_descriptors_agree_with_torch():
    ext, images = _lite0(), _images(20, 64)
    torch_out = extract_descriptors(ext, images, batch_size=8, progress=False, engine="torch")
    ort_out = extract_descriptors(ext, images, batch_size=8, progress=False, engine="onnxruntime")
    np.testing.assert_allclose(ort_out, torch_out, rtol=1e-4, atol=1e-4)


def test_an_unexportable_model_falls_back_to_torch_with_one_line(caplog):
    module = _NumpyInTheMiddle().eval()
    x = torch.randn(2, 3, 8, 8)
    with caplog.at_level(logging.WARNING, logger="vpcframe.features.engine"):
        forward = engines.inference_forward(module, x, "auto", 10**6, CPU, what="the test model")
    assert forward.engine == "torch"
    lines = [r.getMessage() for r in caplog.records]
    assert len(lines) == 1 and lines[0].startswith("ONNX Runtime cannot run the test model")
    assert "\n" not in lines[0]
    with torch.inference_mode():
        torch.testing.assert_close(forward.run(x), module(x))
    with pytest.raises(engines.EngineUnavailable, match="ONNX Runtime cannot run the test model"):
        engines.inference_forward(module, x, "onnxruntime", 2, CPU, what="the test model")
