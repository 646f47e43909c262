"""The one base of the built-in extractors, :class:`TorchExtractor`: it holds, once, what they
share: the construction checks, the fingerprint that keys the feature cache, the preprocessing,
the weights sources (``imagenet`` | ``path`` | ``none``) and, for a CNN described by a
:class:`~vpcframe.extractors.network.NetworkSpec`, its models.

A CNN extractor is a subclass that names its ``config_class`` and its ``network`` spec
(``vpcframe/extractors/resnet.py`` is the shortest example). An extractor without a network
spec (``colorhist``) sets no ``network`` and gives its own ``descriptor_dim``,
``descriptor_options``, ``layer_groups`` and model builders; it has no weights to resolve.
Every class is two levels below the :class:`~vpcframe.plugins.contracts.Extractor` contract at
most (tests/extractors/test_structure.py).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

from vpcframe.extractors.network import NetworkSpec, without_head
from vpcframe.extractors.preprocess import IMAGENET_MEAN, IMAGENET_STD, RESIZE_MODE, normalize_images
from vpcframe.extractors.weights import (
    WeightsMismatchError,
    apply_state_dict,
    file_identity,
    load_state_dict_file,
)
from vpcframe.plugins.contracts import Extractor, PluginConfig

if TYPE_CHECKING:  # torch is imported where it is used: plugin modules stay light to import
    import torch
    from torch import nn

#: Bumped whenever the code that computes descriptors changes their values; part of the
#: fingerprint, so old cache entries are not reused.
DESCRIPTOR_CODE_VERSION = 1


@contextlib.contextmanager
def seeded_init(seed: int) -> Iterator[None]:
    """Run the body with torch's CPU RNG seeded to ``seed``, restoring the caller's RNG state
    afterwards (building a model never perturbs the experiment's random stream)."""
    import torch

    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        yield


class TorchExtractor(Extractor):
    """The built-in extractors' implementation of the :class:`Extractor` contract.

    Preprocessing is :func:`~vpcframe.extractors.preprocess.normalize_images` with :attr:`mean`
    and :attr:`std` at :attr:`input_size`. :meth:`fingerprint` combines the class,
    :meth:`weights_identity`, that preprocessing and :meth:`descriptor_options`.
    """

    #: The CNN this extractor is (``None``: the subclass builds its own models).
    network: ClassVar[NetworkSpec | None] = None
    mean: ClassVar[tuple[float, float, float]] = IMAGENET_MEAN
    std: ClassVar[tuple[float, float, float]] = IMAGENET_STD

    def __init__(self, config: PluginConfig) -> None:
        """Raises :class:`TypeError` if ``config`` is not of the class's ``config_class``, and
        :class:`FileNotFoundError` naming ``extractor.weights_path`` if ``weights=path`` names
        no file."""
        config_class = type(self).config_class
        if not isinstance(config, config_class):
            raise TypeError(f"{type(self).__name__} needs a {config_class.__name__}, "
                            f"got {type(config).__name__}")
        if self._weights(config) == "path":
            self._require_weights_file(config)
        super().__init__(config)
        self._state_memo: dict[str, torch.Tensor] | None = None

    @staticmethod
    def _weights(config: Any) -> str:
        """``config.weights``; ``"none"`` for a config without weights (``colorhist``)."""
        return getattr(config, "weights", "none")

    @staticmethod
    def _weights_file(config: Any) -> Path:
        return Path(str(config.weights_path)).expanduser()

    @classmethod
    def _require_weights_file(cls, config: Any) -> None:
        """Raise :class:`FileNotFoundError` naming ``extractor.weights_path`` if it names no file."""
        if not cls._weights_file(config).is_file():
            raise FileNotFoundError(
                f"extractor.weights_path: no weights file at {str(cls._weights_file(config))!r} "
                "(extractor.weights=path needs a state dict saved with torch.save)")

    # -- identity -------------------------------------------------------------------------------
    @property
    def plugin_name(self) -> str:
        """The entry-point name (``config.name``), or the class name when constructed by hand."""
        return self.config.name or type(self).__name__

    @property
    def descriptor_dim(self) -> int:
        return self._spec().descriptor_dim

    def descriptor_options(self) -> dict[str, Any]:
        """JSON-able options that change the descriptor values (e.g. ``fc6_relu``)."""
        return {} if self.network is None else self.network.descriptor_options(self.config)

    def layer_groups(self) -> list[str]:
        """Parameter-name prefixes of the backbone from input to output, each ending with a dot
        (freezing the first ``n`` freezes the ``n`` lowest stages; see ``model.frozen``)."""
        return [] if self.network is None else list(self.network.layer_groups)

    def weights_identity(self) -> dict[str, Any]:
        """JSON-able identity of the configured weights (the file's content for ``path``)."""
        weights = self._weights(self.config)
        if self.network is None:
            return {"source": "none"}  # nothing pretrained: the descriptor has no weights
        if weights == "path":
            return {"source": "path", **file_identity(self._weights_file(self.config))}
        if weights == "none":
            import torch

            return {"source": "random", "init_seed": self.config.init_seed,
                    "torch": torch.__version__.split("+")[0]}
        return {"source": "imagenet", **self.network.imagenet.identity()}

    def fingerprint(self) -> dict[str, Any]:
        """The feature-cache key: the class (not the entry-point name: an extractor built by
        hand and one built by the registry share entries), :data:`DESCRIPTOR_CODE_VERSION`, the
        descriptor length, the weights, the preprocessing and the descriptor options."""
        cls = type(self)
        return {
            "class": f"{cls.__module__}.{cls.__qualname__}",
            "code_version": DESCRIPTOR_CODE_VERSION,
            "descriptor_dim": self.descriptor_dim,
            "weights": self.weights_identity(),
            "preprocess": {"size": self.input_size, "mean": list(self.mean),
                           "std": list(self.std), "resize": RESIZE_MODE},
            "descriptor": self.descriptor_options(),
        }

    # -- weights --------------------------------------------------------------------------------
    def _weights_source(self) -> str:
        if self._weights(self.config) == "path":
            return f"extractor.weights_path {str(self.config.weights_path)!r}"
        return f"the ImageNet weights of {self.plugin_name}"

    def _state(self) -> Mapping[str, torch.Tensor] | None:
        """The state dict to load (``None`` without pretrained weights), read once per instance."""
        weights = self._weights(self.config)
        if self.network is None or weights == "none":
            return None
        if self._state_memo is None:
            if weights == "path":
                self._state_memo = load_state_dict_file(str(self.config.weights_path))
            else:
                self._state_memo = self.network.imagenet.state(self.config)
        return self._state_memo

    def ensure_weights(self) -> None:
        """Resolve the weights now (read, or download when allowed), so that a missing file
        fails before any long work. Raises the errors of :mod:`vpcframe.extractors.weights`."""
        self._state()

    def check_weights(self) -> None:
        """Fail now if the weights cannot be had, without importing torch where the weights
        are a local file: ``weights=path`` and ImageNet weights whose source knows its file
        (``local_file``) are checked to exist and read at their first use; other ImageNet
        weights (torchvision's hub cache or download) are resolved now (:meth:`ensure_weights`).
        Raises the errors of :mod:`vpcframe.extractors.weights` (``FileNotFoundError`` for a
        missing ``weights_path``)."""
        weights = self._weights(self.config)
        if self.network is None or weights == "none" or self._state_memo is not None:
            return
        if weights == "path":
            self._require_weights_file(self.config)
            return
        local_file = getattr(self.network.imagenet, "local_file", None)
        if local_file is None:
            self.ensure_weights()
        else:
            local_file(self.config)

    def __getstate__(self) -> dict[str, Any]:
        # Loaded state dicts are a cache: do not ship them to spawned processes.
        return {**self.__dict__, "_state_memo": None}

    # -- models ---------------------------------------------------------------------------------
    def preprocess(self, images: Any) -> torch.Tensor:
        """``(B, H, W, 3)`` uint8 tensor → ``(B, 3, S, S)`` float32 in channels-last memory (the
        layout extraction hands models, so nothing is copied again), ``S = input_size``, resized
        if ``H`` or ``W`` differ from ``S``, normalised with :attr:`mean`/:attr:`std`."""
        return normalize_images(images, self.input_size, self.mean, self.std, channels_last=True)

    def _spec(self) -> NetworkSpec:
        if self.network is None:
            raise NotImplementedError(f"{type(self).__name__} has no network spec: it must "
                                      "define this method itself")
        return self.network

    def build_full_model(self, require_head: bool = False) -> nn.Module:
        """The complete ImageNet network with the configured weights, in training mode.

        Layers the checkpoint does not cover keep their seeded random init; with
        ``require_head`` a checkpoint without the ImageNet head is an error.
        """
        spec = self._spec()
        with seeded_init(self.config.init_seed):
            model = spec.architecture(self.config)
        state = self._state()
        if state is not None:
            missing = apply_state_dict(model, state, source=self._weights_source(),
                                       optional_prefixes=spec.head_prefixes)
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
        spec = self._spec()
        if spec.trunk is None:
            return without_head(full, spec.head)
        return spec.trunk(full, self.config, descriptor)

    def build_descriptor_model(self) -> nn.Module:
        """``(B, 3, S, S)`` → ``(B, descriptor_dim)``, in eval mode."""
        return self._trunk(descriptor=True).eval()

    def build_backbone(self) -> tuple[nn.Module, int]:
        """A fresh ``(module, feature_dim)`` with the configured weights, in training mode."""
        return self._trunk(descriptor=False), self._spec().feature_dim
