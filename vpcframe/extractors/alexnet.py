"""AlexNet (torchvision), the paper's network: fc6 descriptors, fine-tuned up to fc7.

Parameter names are torchvision's, so a torchvision state dict loads as is and
``model.frozen`` prefixes read as AlexNet layers:

=================  ==========================================
prefix             layer
=================  ==========================================
``features.0.``    conv1 (11×11, 64)
``features.3.``    conv2 (5×5, 192)
``features.6.``    conv3 (3×3, 384)
``features.8.``    conv4 (3×3, 256)
``features.10.``   conv5 (3×3, 256)
``classifier.1.``  fc6 (9216 → 4096)
``classifier.4.``  fc7 (4096 → 4096)
``classifier.6.``  fc8, the ImageNet head (not in the backbone)
=================  ==========================================
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

from vpcframe.extractors.base import TorchExtractor
from vpcframe.extractors.network import NetworkSpec, check_network_config
from vpcframe.extractors.weights import TorchvisionWeights
from vpcframe.plugins.contracts import ExtractorConfig
from vpcframe.validation import check_bool

if TYPE_CHECKING:  # torch is imported where it is used: plugin modules stay light to import
    from torch import nn

FC6_DIM = 4096
FC7_DIM = 4096


@dataclass
class AlexNetConfig(ExtractorConfig):
    """AlexNet options.

    Attributes:
        weights, weights_path, image_size (default 224, at least 64), init_seed: see
            :func:`~vpcframe.extractors.network.check_network_config`.
        download: with ``weights=imagenet``, allow downloading the torchvision file when it is
            not in the torch hub cache (``false`` never touches the network).
        fc6_relu: descriptor after fc6's ReLU (true, as in the paper) or the raw fc6 output.
    """

    image_size: int = 224
    init_seed: int = 0
    download: bool = True
    fc6_relu: bool = True

    def __post_init__(self) -> None:
        check_network_config(self, min_image_size=64)
        check_bool("extractor.download", self.download)
        check_bool("extractor.fc6_relu", self.fc6_relu)


def _architecture(config: AlexNetConfig) -> nn.Module:
    from torchvision.models import alexnet

    return alexnet(weights=None)


def _trunk(full: nn.Module, config: AlexNetConfig, descriptor: bool) -> nn.Module:
    """The descriptor model: ``(B, 3, S, S)`` → ``(B, 4096)`` fc6 activations (after the ReLU
    unless ``fc6_relu=false``); the backbone: an :class:`~vpcframe.extractors.alexnet_trunk.AlexNetTrunk`
    conv1..fc7 + ReLU, with torchvision's dropouts before fc6 and fc7."""
    from vpcframe.extractors.alexnet_trunk import AlexNetTrunk

    # classifier[0] is dropout (identity in eval), [1] fc6, [2] its ReLU, [3] dropout, [4] fc7,
    # [5] its ReLU, [6] fc8.
    end = (3 if config.fc6_relu else 2) if descriptor else 6
    return AlexNetTrunk(full.features, full.avgpool, full.classifier[:end])


class AlexNetExtractor(TorchExtractor):
    """``alexnet``: descriptor = fc6 (4096-d, after ReLU unless ``fc6_relu=false``); backbone =
    conv1..fc7 with ReLU and dropout (F = 4096), as the paper fine-tunes it with a new head."""

    config_class: ClassVar[type[AlexNetConfig]] = AlexNetConfig
    network: ClassVar[NetworkSpec] = NetworkSpec(
        architecture=_architecture,
        imagenet=TorchvisionWeights("AlexNet_Weights.IMAGENET1K_V1"),
        head="classifier.6",
        descriptor_dim=FC6_DIM,
        feature_dim=FC7_DIM,
        layer_groups=("features.0.", "features.3.", "features.6.", "features.8.", "features.10.",
                      "classifier.1.", "classifier.4."),
        descriptor_options=lambda config: {"layer": "fc6", "relu": config.fc6_relu},
        trunk=_trunk,
    )
