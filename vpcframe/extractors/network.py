"""What describes a CNN extractor: a :class:`NetworkSpec` per network, and the validation of the
fields every CNN config has (:func:`check_network_config`).

A spec says what differs between networks: how to build the complete ImageNet network, where
its ImageNet weights come from, the name of its 1000-way head, how the descriptor model and the
backbone are cut out of it, their widths and the freeze prefixes. Everything else is the same
for all of them and written once in :class:`~vpcframe.extractors.base.TorchExtractor`: the
weights sources ``imagenet`` / ``path`` / ``none`` (random init under ``extractor.init_seed``,
then the weights copied in), the fingerprint, and the models, which keep the full network's
parameter names so that checkpoints and ``model.frozen`` prefixes mean the same thing everywhere.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

from vpcframe.plugins.contracts import ExtractorConfig
from vpcframe.validation import check_choice, check_int

if TYPE_CHECKING:  # torch is imported where it is used: plugin modules stay light to import
    import torch
    from torch import nn


class ImageNetWeights(Protocol):
    """Where a network's ``weights=imagenet`` state dict comes from.

    A source may also have ``local_file(config) -> Path``: the file :meth:`state` reads, found
    without importing torch (raising as :meth:`state` would when it is missing), so that a run
    checks it before its first stage and reads it later
    (:meth:`~vpcframe.extractors.base.TorchExtractor.check_weights`).
    """

    def state(self, config: Any) -> dict[str, torch.Tensor]:
        """The pretrained state dict of the full network (may raise
        :class:`~vpcframe.extractors.weights.WeightsUnavailableError`)."""

    def identity(self) -> dict[str, Any]:
        """JSON-able identity of the pretrained weights, without reading them."""


#: ``(full network, config, descriptor)`` → the descriptor model (``descriptor=True``) or the
#: fine-tuning backbone cut out of the full network, with its parameter names.
TrunkBuilder = Callable[[Any, Any, bool], Any]


def without_head(full: nn.Module, head: str) -> nn.Module:
    """``full`` with its submodule ``head`` (a dotted name) replaced by an identity."""
    from torch import nn

    parent, _, leaf = head.rpartition(".")
    setattr(full.get_submodule(parent) if parent else full, leaf, nn.Identity())
    return full


@dataclass(frozen=True)
class NetworkSpec:
    """What makes one CNN extractor.

    Attributes:
        architecture: ``config`` → the full ImageNet network, randomly initialised (called
            under :func:`~vpcframe.extractors.base.seeded_init`).
        imagenet: the source of its ``weights=imagenet`` state dict.
        head: dotted name of the 1000-way ImageNet classifier in the full network (a
            ``weights=path`` checkpoint may leave it out; neither model has it).
        descriptor_dim: width D of the descriptors.
        feature_dim: width F of the backbone's features.
        layer_groups: parameter-name prefixes of the backbone from input to output.
        descriptor_options: ``config`` → JSON-able options that change the descriptor values.
        trunk: cuts the descriptor model or the backbone out of the full network; ``None``: both
            are the full network without its head.
    """

    architecture: Callable[[Any], Any]
    imagenet: ImageNetWeights
    head: str
    descriptor_dim: int
    feature_dim: int
    layer_groups: tuple[str, ...]
    descriptor_options: Callable[[Any], dict[str, Any]]
    trunk: TrunkBuilder | None = None

    @property
    def head_prefixes(self) -> tuple[str, ...]:
        """Parameter-name prefixes of the ImageNet head."""
        return (f"{self.head}.",)


#: Accepted ``extractor.weights`` of a CNN, and the largest ``extractor.image_size``.
NETWORK_WEIGHTS = ("imagenet", "path", "none")
MAX_IMAGE_SIZE = 1024


def check_network_config(config: ExtractorConfig, min_image_size: int) -> None:
    """Validate the fields every CNN config has: ``weights`` (:data:`NETWORK_WEIGHTS`),
    ``weights_path`` (required with ``weights=path`` and refused otherwise: a path given with
    ``imagenet`` would be silently ignored; whether the file exists is checked when the
    extractor is built), ``image_size`` in ``[min_image_size, MAX_IMAGE_SIZE]`` and
    ``init_seed >= 0`` (the seed of the random initialisation of ``weights=none``, and of any
    layer a checkpoint does not cover)."""
    check_choice("extractor.weights", config.weights, NETWORK_WEIGHTS)
    path = config.weights_path
    if config.weights == "path":
        if not isinstance(path, str) or not path.strip():
            raise ValueError(
                "extractor.weights_path must name a state-dict file when extractor.weights=path, "
                f"got {path!r}"
            )
    elif path not in (None, ""):
        raise ValueError(
            f"extractor.weights_path is only used with extractor.weights=path, but "
            f"extractor.weights={config.weights!r}; set extractor.weights=path or drop the path"
        )
    check_int("extractor.image_size", config.image_size, min_image_size, MAX_IMAGE_SIZE)
    check_int("extractor.init_seed", config.init_seed, 0)
