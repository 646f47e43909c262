"""Contract check of extractor plugins (imports torch, unlike the other checks)."""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from vpcframe.plugins.contracts import Extractor
from vpcframe.testing.contract_checks import _build, _label


def check_extractor(cls: type, name: str = "extractor_under_test", batch: int = 3, **params: Any) -> int:
    """Check an :class:`Extractor` class: ``preprocess`` maps ``(B, S, S, 3)`` uint8 to
    ``(B, 3, S, S)`` float32 (``S = input_size``); the descriptor model gives ``(B, D)`` finite
    float32 (``D = descriptor_dim``), the same twice and row by row independent of the batch;
    ``build_backbone`` gives ``(module, F)`` mapping to ``(B, F)``; ``fingerprint`` is
    JSON-able and stable. Pass ``weights="none"`` to skip pretrained weights. Returns D.
    """
    import torch

    assert isinstance(cls, type) and issubclass(cls, Extractor), f"{cls!r} is not an Extractor subclass"
    label = _label(cls, params)
    extractor = _build(cls, name, params)
    extractor.check_weights()  # what a run calls first
    extractor.ensure_weights()
    size, dim = int(extractor.input_size), int(extractor.descriptor_dim)
    assert size >= 1 and dim >= 1, f"{label}: input_size {size}, descriptor_dim {dim}"
    images = torch.from_numpy(np.random.default_rng(4).integers(0, 256, (batch, size, size, 3),
                                                                  dtype=np.uint8))
    x = extractor.preprocess(images)
    assert tuple(x.shape) == (batch, 3, size, size) and x.dtype == torch.float32, \
        f"{label}: preprocess gave {x.dtype} {tuple(x.shape)}, expected float32 {(batch, 3, size, size)}"
    model = extractor.build_descriptor_model().eval()
    with torch.inference_mode():
        y, again, single = model(x), model(x), model(x[:1])
    assert tuple(y.shape) == (batch, dim), f"{label}: descriptors {tuple(y.shape)}, expected {(batch, dim)}"
    assert y.dtype == torch.float32 and torch.isfinite(y).all(), f"{label}: descriptors not finite float32"
    assert torch.allclose(y, again), f"{label}: the descriptor model is not deterministic in eval mode"
    assert torch.allclose(y[:1], single, atol=1e-5), f"{label}: a descriptor depends on the rest of the batch"
    backbone, features = extractor.build_backbone()
    assert isinstance(features, int) and features >= 1, f"{label}: build_backbone gave F={features!r}"
    with torch.inference_mode():
        out = backbone.eval()(x)
    assert tuple(out.shape) == (batch, features), \
        f"{label}: the backbone gave {tuple(out.shape)}, expected {(batch, features)}"
    fingerprint = extractor.fingerprint()
    assert json.dumps(fingerprint, sort_keys=True) == json.dumps(_build(cls, name, params).fingerprint(),
                                                                 sort_keys=True), \
        f"{label}: fingerprint() differs between two equal extractors"
    return dim
