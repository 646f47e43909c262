"""ResNet-18 / ResNet-50 (torchvision): the globally pooled penultimate layer.

The descriptor model and the backbone are the torchvision ResNet with ``fc`` replaced by an
identity, so parameter names are torchvision's:

==============  =====================================
prefix          stage
==============  =====================================
``conv1.``      7×7 stem convolution
``bn1.``        stem batch norm
``layer1.``     stage 1 (stride 4 overall)
``layer2.``     stage 2 (stride 8)
``layer3.``     stage 3 (stride 16)
``layer4.``     stage 4 (stride 32), then global average pooling
``fc.``         the ImageNet head (not in the backbone)
==============  =====================================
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

LAYER_GROUPS = ("conv1.", "bn1.", "layer1.", "layer2.", "layer3.", "layer4.")


@dataclass
class ResNetConfig(ExtractorConfig):
    """ResNet options.

    Attributes:
        weights, weights_path, image_size (default 224), init_seed: see
            :func:`~vpcframe.extractors.network.check_network_config`.
        download: with ``weights=imagenet``, allow downloading the torchvision file when it is
            not in the torch hub cache (``false`` never touches the network).
    """

    image_size: int = 224
    init_seed: int = 0
    download: bool = True

    def __post_init__(self) -> None:
        check_network_config(self, min_image_size=32)
        check_bool("extractor.download", self.download)


def resnet_spec(arch: str, pooled_dim: int, weights: str) -> NetworkSpec:
    """The torchvision ResNet ``arch`` (``resnet18``, ``resnet50``) whose pooled penultimate
    layer is ``pooled_dim`` wide, with the ImageNet weights ``weights``: descriptor model and
    backbone are both the network without ``fc``, so D = F = ``pooled_dim``."""

    def architecture(config: ResNetConfig) -> nn.Module:
        import torchvision.models as tvm

        return getattr(tvm, arch)(weights=None)

    return NetworkSpec(
        architecture=architecture,
        imagenet=TorchvisionWeights(weights),
        head="fc",
        descriptor_dim=pooled_dim,
        feature_dim=pooled_dim,
        layer_groups=LAYER_GROUPS,
        descriptor_options=lambda config: {"layer": "avgpool"},
    )


class ResNet18Extractor(TorchExtractor):
    """``resnet18``: 512-d descriptors and backbone features."""

    config_class: ClassVar[type[ResNetConfig]] = ResNetConfig
    network: ClassVar[NetworkSpec] = resnet_spec("resnet18", 512, "ResNet18_Weights.IMAGENET1K_V1")


class ResNet50Extractor(TorchExtractor):
    """``resnet50``: 2048-d descriptors and backbone features (torchvision's V2 weights)."""

    config_class: ClassVar[type[ResNetConfig]] = ResNetConfig
    network: ClassVar[NetworkSpec] = resnet_spec("resnet50", 2048, "ResNet50_Weights.IMAGENET1K_V2")
