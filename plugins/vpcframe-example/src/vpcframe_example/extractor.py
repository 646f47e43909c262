"""``gray_tiles``: a grey-level thumbnail descriptor (no network) and a small random CNN to
fine-tune. torch is imported inside the methods, so listing plugins does not load it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from vpcframe.api import PLUGIN_API_VERSION, Extractor, ExtractorConfig, check_choice, check_int


@dataclass
class GrayTilesConfig(ExtractorConfig):
    """``tiles``: the descriptor is the ``tiles`` × ``tiles`` grey thumbnail, zero-mean and unit
    norm (``tiles²``-d); ``width``: channels of the fine-tuning CNN; ``weights``: only
    ``none`` (nothing is pretrained); ``image_size``: side in pixels (a multiple of ``tiles``)."""

    weights: str = "none"
    image_size: int = 32
    tiles: int = 8
    width: int = 16

    def __post_init__(self) -> None:
        check_choice("extractor.weights", self.weights, ("none",))
        check_int("extractor.tiles", self.tiles, 1, 64)
        check_int("extractor.width", self.width, 1, 256)
        check_int("extractor.image_size", self.image_size, self.tiles, 1024)
        if self.image_size % self.tiles:
            raise ValueError(f"extractor.image_size={self.image_size} must be a multiple of "
                             f"extractor.tiles={self.tiles}")


class GrayTilesExtractor(Extractor):
    """Descriptor ``(B, tiles²)`` float32; backbone ``(B, 2·width)`` float32."""

    config_class = GrayTilesConfig
    plugin_api_version = PLUGIN_API_VERSION

    @property
    def descriptor_dim(self) -> int:
        return self.config.tiles ** 2

    def preprocess(self, images: Any) -> Any:
        """``(B, S, S, 3)`` uint8 → ``(B, 3, S, S)`` float32 in [-1, 1]."""
        return images.permute(0, 3, 1, 2).float().div(127.5).sub(1.0)

    def build_descriptor_model(self) -> Any:
        import torch
        from torch import nn

        tiles = self.config.tiles

        class Thumbnail(nn.Module):
            def forward(self, x: torch.Tensor) -> torch.Tensor:
                gray = nn.functional.adaptive_avg_pool2d(x.mean(dim=1, keepdim=True), tiles).flatten(1)
                gray = gray - gray.mean(dim=1, keepdim=True)
                return gray / gray.norm(dim=1, keepdim=True).clamp_min(1e-6)

        return Thumbnail().eval()

    def build_backbone(self) -> tuple[Any, int]:
        import torch
        from torch import nn

        width = self.config.width
        generator_state = torch.random.get_rng_state()
        torch.manual_seed(0)  # the same random initialisation every time
        try:
            net = nn.Sequential(
                nn.Conv2d(3, width, 3, padding=1), nn.BatchNorm2d(width), nn.ReLU(),
                nn.MaxPool2d(2),
                nn.Conv2d(width, 2 * width, 3, padding=1), nn.BatchNorm2d(2 * width), nn.ReLU(),
                nn.AdaptiveAvgPool2d(1), nn.Flatten(),
            )
        finally:
            torch.random.set_rng_state(generator_state)
        return net, 2 * width

    def fingerprint(self) -> dict[str, Any]:
        return {"extractor": "gray_tiles", "tiles": self.config.tiles,
                "image_size": self.config.image_size}
