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
from typing import TYPE_CHECKING, Any, ClassVar

from vpcframe.extractors.torchvision_net import TorchvisionConfig, TorchvisionExtractor

if TYPE_CHECKING:  # torch is imported where it is used: plugin modules stay light to import
    from torch import nn


@dataclass
class ResNetConfig(TorchvisionConfig):
    """ResNet options: those of :class:`TorchvisionConfig` (``image_size`` default 224)."""

    MIN_IMAGE_SIZE: ClassVar[int] = 32

    image_size: int = 224


class _ResNetExtractor(TorchvisionExtractor):
    """Common part of the ResNet extractors; subclasses set the depth and its dimensions."""

    config_class: ClassVar[type[ResNetConfig]] = ResNetConfig
    head_prefixes: ClassVar[tuple[str, ...]] = ("fc.",)
    #: torchvision builder name (``resnet18``, ``resnet50``).
    arch: ClassVar[str] = ""
    #: Width of the pooled penultimate layer.
    pooled_dim: ClassVar[int] = 0

    @property
    def descriptor_dim(self) -> int:
        return self.pooled_dim

    def descriptor_options(self) -> dict[str, Any]:
        return {"layer": "avgpool"}

    def layer_groups(self) -> list[str]:
        return ["conv1.", "bn1.", "layer1.", "layer2.", "layer3.", "layer4."]

    def _architecture(self) -> nn.Module:
        import torchvision.models as tvm

        return getattr(tvm, self.arch)(weights=None)

    def _trunk(self) -> nn.Module:
        from torch import nn

        model = self.build_full_model()
        model.fc = nn.Identity()
        return model

    def build_descriptor_model(self) -> nn.Module:
        """``(B, 3, S, S)`` → ``(B, D)`` pooled ``layer4`` activations, eval mode."""
        return self._trunk().eval()

    def build_backbone(self) -> tuple[nn.Module, int]:
        """A fresh ``(resnet without fc, D)`` in training mode."""
        return self._trunk(), self.pooled_dim


class ResNet18Extractor(_ResNetExtractor):
    """``resnet18``: 512-d descriptors and backbone features."""

    arch: ClassVar[str] = "resnet18"
    pooled_dim: ClassVar[int] = 512
    imagenet_weights_name: ClassVar[str] = "ResNet18_Weights.IMAGENET1K_V1"


class ResNet50Extractor(_ResNetExtractor):
    """``resnet50``: 2048-d descriptors and backbone features (torchvision's V2 weights)."""

    arch: ClassVar[str] = "resnet50"
    pooled_dim: ClassVar[int] = 2048
    imagenet_weights_name: ClassVar[str] = "ResNet50_Weights.IMAGENET1K_V2"
