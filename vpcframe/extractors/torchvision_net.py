"""Extractors built on torchvision classification models (AlexNet, ResNet).

``weights=imagenet`` uses the torchvision weights API: the file is read from the torch hub cache
(``$TORCH_HOME/hub/checkpoints/<file>``) and downloaded there only when absent and
``extractor.download`` is true. Offline, a missing file is a
:class:`~vpcframe.extractors.weights.WeightsUnavailableError` telling how to supply it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

from vpcframe.extractors.base import NetworkExtractorConfig
from vpcframe.extractors.network import NetworkExtractor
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


class TorchvisionExtractor(NetworkExtractor):
    """A :class:`NetworkExtractor` whose ImageNet weights are a torchvision ``WeightsEnum``."""

    config_class: ClassVar[type[TorchvisionConfig]] = TorchvisionConfig
    #: Dotted name of the torchvision weights member, e.g. ``"AlexNet_Weights.IMAGENET1K_V1"``.
    imagenet_weights_name: ClassVar[str] = ""

    def imagenet_weights(self) -> Any:
        """The torchvision ``WeightsEnum`` member used for ``weights=imagenet``."""
        import torchvision.models as tvm

        enum_name, member = self.imagenet_weights_name.split(".")
        return getattr(getattr(tvm, enum_name), member)

    def _imagenet_state(self) -> dict[str, torch.Tensor]:
        return torchvision_state_dict(self.imagenet_weights(), download=self.config.download)

    def _imagenet_identity(self) -> dict[str, Any]:
        return {
            "provider": "torchvision",
            "weights": self.imagenet_weights_name,
            "file": torchvision_file_name(self.imagenet_weights()),
        }
