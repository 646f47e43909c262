"""CNN extractors whose weights come from ``imagenet`` / ``path`` / ``none``.

:class:`NetworkExtractor` builds the complete ImageNet network (random init under
``extractor.init_seed``, then the weights copied in); the descriptor model and the fine-tuning
backbone are cut out of that network by the subclasses, keeping the original parameter names
so that checkpoints and ``model.frozen`` prefixes mean the same thing everywhere.
"""

from __future__ import annotations

from abc import abstractmethod
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

from vpcframe.extractors.base import BaseExtractor, NetworkExtractorConfig, seeded_init
from vpcframe.extractors.weights import (
    WeightsMismatchError,
    apply_state_dict,
    file_identity,
    load_state_dict_file,
)

if TYPE_CHECKING:  # torch is imported where it is used: plugin modules stay light to import
    import torch
    from torch import nn


class NetworkExtractor(BaseExtractor):
    """Base of the CNN extractors (AlexNet, ResNet, EfficientNet-Lite0).

    Subclasses define :meth:`_architecture` (a randomly initialised full network),
    :meth:`_imagenet_state` / :meth:`_imagenet_identity` (the pretrained file) and
    :attr:`head_prefixes` (the names of the 1000-way ImageNet classifier, which a
    ``weights=path`` checkpoint may leave out).
    """

    config_class: ClassVar[type[NetworkExtractorConfig]] = NetworkExtractorConfig
    #: Parameter-name prefixes of the ImageNet classification head of the full network.
    head_prefixes: ClassVar[tuple[str, ...]] = ()

    def __init__(self, config: NetworkExtractorConfig) -> None:
        super().__init__(config)
        self._state_memo: dict[str, torch.Tensor] | None = None

    # -- to implement ---------------------------------------------------------------------------
    @abstractmethod
    def _architecture(self) -> nn.Module:
        """The full ImageNet network, randomly initialised (called under a seeded RNG)."""

    @abstractmethod
    def _imagenet_state(self) -> dict[str, torch.Tensor]:
        """The pretrained state dict of the full network (may raise WeightsUnavailableError)."""

    @abstractmethod
    def _imagenet_identity(self) -> dict[str, Any]:
        """JSON-able identity of the pretrained weights (without reading them)."""

    # -- weights --------------------------------------------------------------------------------
    def _weights_source(self) -> str:
        if self.config.weights == "path":
            return f"extractor.weights_path {str(self.config.weights_path)!r}"
        return f"the ImageNet weights of {self.plugin_name}"

    def _state(self) -> dict[str, torch.Tensor] | None:
        """The state dict to load (``None`` for ``weights=none``), read once per instance."""
        if self.config.weights == "none":
            return None
        if self._state_memo is None:
            if self.config.weights == "path":
                self._state_memo = load_state_dict_file(str(self.config.weights_path))
            else:
                self._state_memo = self._imagenet_state()
        return self._state_memo

    def ensure_weights(self) -> None:
        self._state()

    def weights_identity(self) -> dict[str, Any]:
        weights = self.config.weights
        if weights == "path":
            return {"source": "path", **file_identity(Path(str(self.config.weights_path)).expanduser())}
        if weights == "none":
            import torch

            return {"source": "random", "init_seed": self.config.init_seed,
                    "torch": torch.__version__.split("+")[0]}
        return {"source": "imagenet", **self._imagenet_identity()}

    # -- models ---------------------------------------------------------------------------------
    def build_full_model(self, require_head: bool = False) -> nn.Module:
        """The complete ImageNet network with the configured weights, in training mode.

        Layers the checkpoint does not cover keep their seeded random init; with
        ``require_head`` a checkpoint without the ImageNet head is an error.
        """
        with seeded_init(self.config.init_seed):
            model = self._architecture()
        state = self._state()
        if state is not None:
            missing = apply_state_dict(
                model, state, source=self._weights_source(), optional_prefixes=self.head_prefixes
            )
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
