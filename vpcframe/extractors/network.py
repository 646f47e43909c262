"""The CNN extractors: one class, :class:`NetworkExtractor`, and a :class:`NetworkSpec` per network.

A spec says what differs between networks: how to build the complete ImageNet network, where
its ImageNet weights come from, the name of its 1000-way head, how the descriptor model and the
backbone are cut out of it, their widths, the freeze prefixes and the preprocessing. Everything
else is the same for all of them and written once here: the weights sources ``imagenet`` /
``path`` / ``none`` (random init under ``extractor.init_seed``, then the weights copied in), the
fingerprint, and the models, which keep the full network's parameter names so that checkpoints
and ``model.frozen`` prefixes mean the same thing everywhere.

A network extractor is a subclass that names its ``config_class`` and its ``network`` spec
(``vpcframe/extractors/resnet.py`` is the shortest example).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Protocol

from vpcframe.extractors.base import (
    NetworkExtractorConfig,
    check_construction,
    descriptor_fingerprint,
    seeded_init,
)
from vpcframe.extractors.preprocess import IMAGENET_MEAN, IMAGENET_STD, normalize_images
from vpcframe.extractors.weights import (
    WeightsMismatchError,
    apply_state_dict,
    file_identity,
    load_state_dict_file,
)
from vpcframe.plugins.contracts import Extractor

if TYPE_CHECKING:  # torch is imported where it is used: plugin modules stay light to import
    import torch
    from torch import nn


class ImageNetWeights(Protocol):
    """Where a network's ``weights=imagenet`` state dict comes from."""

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
        mean, std: per-channel statistics of the preprocessing (ImageNet's).
    """

    architecture: Callable[[Any], Any]
    imagenet: ImageNetWeights
    head: str
    descriptor_dim: int
    feature_dim: int
    layer_groups: tuple[str, ...]
    descriptor_options: Callable[[Any], dict[str, Any]]
    trunk: TrunkBuilder | None = None
    mean: tuple[float, float, float] = IMAGENET_MEAN
    std: tuple[float, float, float] = IMAGENET_STD

    @property
    def head_prefixes(self) -> tuple[str, ...]:
        """Parameter-name prefixes of the ImageNet head."""
        return (f"{self.head}.",)


class NetworkExtractor(Extractor):
    """A CNN extractor, defined by its :attr:`network` spec and its ``config_class`` (a
    :class:`~vpcframe.extractors.base.NetworkExtractorConfig`)."""

    config_class: ClassVar[type[NetworkExtractorConfig]] = NetworkExtractorConfig
    #: The network; set by each subclass.
    network: ClassVar[NetworkSpec]

    config: NetworkExtractorConfig

    def __init__(self, config: NetworkExtractorConfig) -> None:
        check_construction(self, config)
        super().__init__(config)
        self._state_memo: dict[str, torch.Tensor] | None = None

    # -- identity -------------------------------------------------------------------------------
    @property
    def plugin_name(self) -> str:
        """The entry-point name (``config.name``), or the class name when constructed by hand."""
        return self.config.name or type(self).__name__

    @property
    def descriptor_dim(self) -> int:
        return self.network.descriptor_dim

    def descriptor_options(self) -> dict[str, Any]:
        """JSON-able options that change the descriptor values (e.g. ``fc6_relu``)."""
        return self.network.descriptor_options(self.config)

    def layer_groups(self) -> list[str]:
        """Parameter-name prefixes of the backbone from input to output, each ending with a dot
        (freezing the first ``n`` freezes the ``n`` lowest stages; see ``model.frozen``)."""
        return list(self.network.layer_groups)

    def weights_identity(self) -> dict[str, Any]:
        """JSON-able identity of the configured weights (the file's content for ``path``)."""
        weights = self.config.weights
        if weights == "path":
            return {"source": "path", **file_identity(Path(str(self.config.weights_path)).expanduser())}
        if weights == "none":
            import torch

            return {"source": "random", "init_seed": self.config.init_seed,
                    "torch": torch.__version__.split("+")[0]}
        return {"source": "imagenet", **self.network.imagenet.identity()}

    def fingerprint(self) -> dict[str, Any]:
        """Identity of weights, preprocessing and descriptor options (the feature-cache key)."""
        spec = self.network
        return descriptor_fingerprint(self, self.weights_identity(), self.descriptor_options(),
                                      spec.mean, spec.std)

    # -- weights --------------------------------------------------------------------------------
    def _weights_source(self) -> str:
        if self.config.weights == "path":
            return f"extractor.weights_path {str(self.config.weights_path)!r}"
        return f"the ImageNet weights of {self.plugin_name}"

    def _state(self) -> Mapping[str, torch.Tensor] | None:
        """The state dict to load (``None`` for ``weights=none``), read once per instance."""
        if self.config.weights == "none":
            return None
        if self._state_memo is None:
            if self.config.weights == "path":
                self._state_memo = load_state_dict_file(str(self.config.weights_path))
            else:
                self._state_memo = self.network.imagenet.state(self.config)
        return self._state_memo

    def ensure_weights(self) -> None:
        """Resolve the weights now (read, or download when allowed), so that a missing file
        fails before any long work. Raises the errors of :mod:`vpcframe.extractors.weights`."""
        self._state()

    def __getstate__(self) -> dict[str, Any]:
        # Loaded state dicts are a cache: do not ship them to spawned processes.
        return {**self.__dict__, "_state_memo": None}

    # -- models ---------------------------------------------------------------------------------
    def preprocess(self, images: Any) -> torch.Tensor:
        """``(B, H, W, 3)`` uint8 tensor → ``(B, 3, S, S)`` float32 in channels-last memory
        (the CNNs' fast layout), ``S = input_size``, resized if ``H`` or ``W`` differ from
        ``S``, normalised with the spec's mean and std."""
        return normalize_images(images, self.input_size, self.network.mean, self.network.std,
                                channels_last=True)

    def build_full_model(self, require_head: bool = False) -> nn.Module:
        """The complete ImageNet network with the configured weights, in training mode.

        Layers the checkpoint does not cover keep their seeded random init; with
        ``require_head`` a checkpoint without the ImageNet head is an error.
        """
        with seeded_init(self.config.init_seed):
            model = self.network.architecture(self.config)
        state = self._state()
        if state is not None:
            missing = apply_state_dict(model, state, source=self._weights_source(),
                                       optional_prefixes=self.network.head_prefixes)
            if missing and require_head:
                raise WeightsMismatchError(
                    f"{self._weights_source()} has no ImageNet classifier head "
                    f"(missing {', '.join(sorted(missing))}); it can give descriptors and a "
                    "backbone, not ImageNet predictions"
                )
        return model

    def build_imagenet_classifier(self) -> nn.Module:
        """The full 1000-way ImageNet classifier in eval mode: preprocessed ``(B, 3, S, S)`` →
        ``(B, 1000)`` logits. For sanity checks of the weights (and of :meth:`preprocess`)."""
        return self.build_full_model(require_head=True).eval()

    def _trunk(self, descriptor: bool) -> nn.Module:
        full = self.build_full_model()
        if self.network.trunk is None:
            return without_head(full, self.network.head)
        return self.network.trunk(full, self.config, descriptor)

    def build_descriptor_model(self) -> nn.Module:
        """``(B, 3, S, S)`` → ``(B, descriptor_dim)``, in eval mode."""
        return self._trunk(descriptor=True).eval()

    def build_backbone(self) -> tuple[nn.Module, int]:
        """A fresh ``(module, feature_dim)`` with the configured weights, in training mode."""
        return self._trunk(descriptor=False), self.network.feature_dim
