"""EfficientNet-Lite0's symmetric "same" paddings are folded into their convolutions: the
network computes what the package's unfolded one does (forward and gradients), with the same
parameter names, and without the copies the separate padding modules made."""

from __future__ import annotations

import torch
from efficientnet_lite_pytorch import EfficientNet
from torch import nn

from vpcframe.extractors.efficientnet import (
    MODEL_NAME,
    EfficientNetLite0Config,
    EfficientNetLite0Extractor,
    fold_symmetric_padding,
)


def _pads(net: nn.Module) -> list[tuple[int, ...]]:
    return [m.padding for m in net.modules() if isinstance(m, nn.ZeroPad2d)]


def test_folded_network_matches_the_package_forward_and_backward():
    torch.manual_seed(0)
    plain = EfficientNet.from_name(MODEL_NAME, image_size=96, dropout_rate=0.0, drop_connect_rate=0.0)
    folded = EfficientNet.from_name(MODEL_NAME, image_size=96, dropout_rate=0.0, drop_connect_rate=0.0)
    folded.load_state_dict(plain.state_dict())
    before = _pads(folded)
    n = fold_symmetric_padding(folded)
    after = _pads(folded)
    assert n > 0 and len(after) == len(before) - n
    assert all(p[0] != p[1] or p[2] != p[3] for p in after)  # only asymmetric ones remain
    assert list(folded.state_dict()) == list(plain.state_dict())

    x = torch.randn(4, 3, 96, 96)
    for net in (plain, folded):
        net.train()
    y_plain, y_folded = plain(x), folded(x)
    torch.testing.assert_close(y_folded, y_plain, rtol=1e-5, atol=1e-5)
    y_plain.square().mean().backward()
    y_folded.square().mean().backward()
    for (name, p), q in zip(plain.named_parameters(), folded.parameters()):
        torch.testing.assert_close(q.grad, p.grad, rtol=1e-4, atol=1e-6, msg=name)


def test_the_extractor_builds_folded_networks():
    ext = EfficientNetLite0Extractor(EfficientNetLite0Config(weights="none", image_size=64))
    backbone, _ = ext.build_backbone()
    assert fold_symmetric_padding(backbone) == 0  # already folded
    assert len(_pads(backbone)) > 0  # the stride-2 (asymmetric) ones stay
    assert ext.fingerprint()["descriptor"]["padding"] == "tf-same-folded"
