"""What the torchvision networks (AlexNet, ResNet) share: the ``download`` option and their
ImageNet weights, a torchvision ``WeightsEnum`` member.

``weights=imagenet`` uses the torchvision weights API: the file is read from the torch hub cache
(``$TORCH_HOME/hub/checkpoints/<file>``) and downloaded there only when absent and
``extractor.download`` is true. Offline, a missing file is a
:class:`~vpcframe.extractors.weights.WeightsUnavailableError` telling how to supply it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from vpcframe.extractors.base import NetworkExtractorConfig
from vpcframe.extractors.weights import torchvision_file_name, torchvision_state_dict
from vpcframe.validation import check_bool

if TYPE_CHECKING:  # torch is imported where it is used: plugin modules stay light to import
    import torch


@dataclass
class TorchvisionConfig(NetworkExtractorConfig):
    """Config of a torchvision extractor (fields of :class:`NetworkExtractorConfig`, plus:)

    Attributes:
        download: with ``weights=imagenet``, allow downloading the file when it is not in the
            torch hub cache (``false`` never touches the network).
    """

    image_size: int = 224
    download: bool = True

    def __post_init__(self) -> None:
        super().__post_init__()
        check_bool("extractor.download", self.download)


@dataclass(frozen=True)
class TorchvisionWeights:
    """The ImageNet weights of a torchvision model (a
    :class:`~vpcframe.extractors.network.ImageNetWeights`).

    Attributes:
        name: dotted name of the torchvision weights member, e.g. ``"AlexNet_Weights.IMAGENET1K_V1"``.
    """

    name: str

    def member(self) -> Any:
        """The torchvision ``WeightsEnum`` member."""
        import torchvision.models as tvm

        enum_name, member = self.name.split(".")
        return getattr(getattr(tvm, enum_name), member)

    def state(self, config: TorchvisionConfig) -> dict[str, torch.Tensor]:
        """The state dict, from the torch hub cache or downloaded if ``config.download``."""
        return torchvision_state_dict(self.member(), download=config.download)

    def identity(self) -> dict[str, Any]:
        return {
            "provider": "torchvision",
            "weights": self.name,
            "file": torchvision_file_name(self.member()),
        }
