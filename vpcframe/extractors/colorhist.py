"""``colorhist``: a classical colour-histogram descriptor (no network), for fast baselines and
tests. Its backbone is a small CNN with random initialisation (NOT pretrained), so that
``extractor=colorhist`` still trains end to end, fast.

Nothing is pretrained, so its config has no ``weights``/``weights_path`` (it derives from
:class:`~vpcframe.plugins.contracts.PluginConfig`, not from ``ExtractorConfig``):
``extractor.weights=...`` is refused as a key colorhist does not have. The torch modules are
in :mod:`vpcframe.extractors.histogram` (imported when a model is built)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, List

from vpcframe.extractors.base import TorchExtractor, seeded_init
from vpcframe.plugins.contracts import PluginConfig
from vpcframe.validation import check_choice, check_int

if TYPE_CHECKING:  # torch is imported where it is used: plugin modules stay light to import
    from torch import nn

#: Accepted ``extractor.color_space`` and ``extractor.norm`` values (those that
#: :class:`~vpcframe.extractors.histogram.ColorHistogram` implements).
COLOR_SPACES = ("hsv", "rgb")
NORMS = ("l1", "l2")

MAX_DESCRIPTOR_DIM = 1 << 16


@dataclass
class ColorHistConfig(PluginConfig):
    """Colour-histogram options.

    Attributes:
        image_size: side in pixels the images are loaded/resized at (default 64).
        color_space: ``hsv`` or ``rgb``.
        bins: number of intervals of each of the three channels (joint histogram).
        grid: the image is cut into ``grid`` × ``grid`` cells, one histogram each.
        norm: ``l1`` (the descriptor sums to 1) or ``l2`` (unit Euclidean norm).
        backbone_width: channels of the first stage of the small fine-tuning CNN.
        backbone_stages: number of conv stages of that CNN (needs ``image_size >= 2^stages``).
        init_seed: seed of the CNN's random initialisation.
    """

    image_size: int = 64
    color_space: str = "hsv"
    bins: List[int] = field(default_factory=lambda: [8, 4, 4])
    grid: int = 1
    norm: str = "l1"
    backbone_width: int = 16
    backbone_stages: int = 4
    init_seed: int = 0

    def __post_init__(self) -> None:
        check_choice("extractor.color_space", self.color_space, COLOR_SPACES)
        check_choice("extractor.norm", self.norm, NORMS)
        bins = list(self.bins) if isinstance(self.bins, (list, tuple)) else self.bins
        if not (isinstance(bins, list) and len(bins) == 3
                and all(isinstance(b, int) and not isinstance(b, bool) and 1 <= b <= 64 for b in bins)):
            raise ValueError(
                f"extractor.bins must be three integers in [1, 64] (one per channel), got {self.bins!r}"
            )
        check_int("extractor.grid", self.grid, 1, 16)
        check_int("extractor.backbone_width", self.backbone_width, 1, 512)
        check_int("extractor.backbone_stages", self.backbone_stages, 1, 8)
        check_int("extractor.image_size", self.image_size,
                  max(2**self.backbone_stages, self.grid), 1024)
        check_int("extractor.init_seed", self.init_seed, 0)
        dim = bins[0] * bins[1] * bins[2] * self.grid**2
        if dim > MAX_DESCRIPTOR_DIM:
            raise ValueError(
                f"extractor.bins and extractor.grid give {dim}-d descriptors; at most "
                f"{MAX_DESCRIPTOR_DIM} are allowed"
            )


class ColorHistExtractor(TorchExtractor):
    """``colorhist``: descriptor = joint colour histogram (``prod(bins) · grid²``-d);
    backbone = :class:`SmallConvNet`, randomly initialised with ``init_seed``."""

    config_class: ClassVar[type[ColorHistConfig]] = ColorHistConfig

    config: ColorHistConfig

    @property
    def descriptor_dim(self) -> int:
        b0, b1, b2 = self.config.bins
        return b0 * b1 * b2 * self.config.grid**2

    def descriptor_options(self) -> dict[str, Any]:
        cfg = self.config
        return {"color_space": cfg.color_space, "bins": list(cfg.bins), "grid": cfg.grid,
                "norm": cfg.norm}

    def layer_groups(self) -> list[str]:
        return [f"features.{i}." for i in range(self.config.backbone_stages)]

    def build_descriptor_model(self) -> nn.Module:
        from vpcframe.extractors.histogram import ColorHistogram

        cfg = self.config
        return ColorHistogram(self.mean, self.std, cfg.color_space, cfg.bins, cfg.grid, cfg.norm).eval()

    def build_backbone(self) -> tuple[nn.Module, int]:
        """A fresh randomly initialised :class:`SmallConvNet` (not pretrained) and its width."""
        from vpcframe.extractors.histogram import SmallConvNet

        with seeded_init(self.config.init_seed):
            net = SmallConvNet(self.config.backbone_width, self.config.backbone_stages)
        return net, net.out_dim
