"""What the built-in extractors share: the weights fields' validation, the construction checks,
preprocessing, seeded construction and the fingerprint that keys the feature cache.

:class:`BaseExtractor` is the common implementation for an extractor without a network of its
own (``colorhist``, or a plugin's); its subclasses provide :meth:`BaseExtractor.descriptor_options`,
:meth:`BaseExtractor.weights_identity`, :meth:`BaseExtractor.layer_groups` and the two builders of
the :class:`~vpcframe.plugins.contracts.Extractor` contract. The CNN extractors are
:class:`~vpcframe.extractors.network.NetworkExtractor` (described by a ``NetworkSpec``), which
use the same :func:`check_construction` and :func:`descriptor_fingerprint`.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

from vpcframe.extractors.preprocess import (
    IMAGENET_MEAN,
    IMAGENET_STD,
    RESIZE_MODE,
    normalize_images,
)
from vpcframe.plugins.contracts import Extractor, ExtractorConfig
from vpcframe.validation import check_choice, check_int

if TYPE_CHECKING:  # torch is imported where it is used: plugin modules stay light to import
    import torch

#: Bumped whenever the code that computes descriptors changes their values; part of the
#: fingerprint, so old cache entries are not reused.
DESCRIPTOR_CODE_VERSION = 1

MAX_IMAGE_SIZE = 1024


def check_weights_fields(config: ExtractorConfig, choices: tuple[str, ...]) -> None:
    """Validate ``weights`` against ``choices`` and ``weights_path`` against ``weights``.

    ``weights_path`` is required with ``weights=path`` and refused otherwise (a path given with
    ``imagenet`` would otherwise be silently ignored). Whether the file exists is checked when
    the extractor is constructed.
    """
    check_choice("extractor.weights", config.weights, choices)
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


@dataclass
class NetworkExtractorConfig(ExtractorConfig):
    """Config of a CNN extractor.

    Attributes:
        weights: ``imagenet`` | ``path`` | ``none``.
        weights_path: state-dict file, required with ``weights=path`` (and only then).
        image_size: side in pixels of the network input (images are resized to it if needed).
        init_seed: seed of the random initialisation used with ``weights=none`` (and for any
            layer a checkpoint does not cover), so that descriptors are reproducible.
    """

    #: Smallest image side the architecture accepts.
    MIN_IMAGE_SIZE: ClassVar[int] = 32
    #: Accepted values of ``weights``.
    WEIGHTS: ClassVar[tuple[str, ...]] = ("imagenet", "path", "none")

    init_seed: int = 0

    def __post_init__(self) -> None:
        check_weights_fields(self, self.WEIGHTS)
        check_int("extractor.image_size", self.image_size, self.MIN_IMAGE_SIZE, MAX_IMAGE_SIZE)
        check_int("extractor.init_seed", self.init_seed, 0)


@contextlib.contextmanager
def seeded_init(seed: int) -> Iterator[None]:
    """Run the body with torch's CPU RNG seeded to ``seed``, restoring the caller's RNG state
    afterwards (building a model never perturbs the experiment's random stream)."""
    import torch

    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        yield


def check_construction(extractor: Extractor, config: ExtractorConfig) -> None:
    """The checks of an extractor's constructor: ``config`` is an instance of the extractor's
    ``config_class`` (:class:`TypeError` otherwise), and with ``weights=path`` the file exists
    (:class:`FileNotFoundError` naming ``extractor.weights_path`` otherwise)."""
    config_class = type(extractor).config_class
    if not isinstance(config, config_class):
        raise TypeError(
            f"{type(extractor).__name__} needs a {config_class.__name__}, got {type(config).__name__}"
        )
    if config.weights == "path":
        path = Path(str(config.weights_path)).expanduser()
        if not path.is_file():
            raise FileNotFoundError(
                f"extractor.weights_path: no weights file at {str(path)!r} "
                "(extractor.weights=path needs a state dict saved with torch.save)"
            )


def descriptor_fingerprint(extractor: Extractor, weights: dict[str, Any], descriptor: dict[str, Any],
                           mean: Sequence[float], std: Sequence[float]) -> dict[str, Any]:
    """The feature-cache key of ``extractor``: its class, :data:`DESCRIPTOR_CODE_VERSION`, the
    descriptor length, ``weights`` (the identity of the weights), its preprocessing (input size,
    ``mean``/``std`` of :func:`normalize_images`, :data:`RESIZE_MODE`) and ``descriptor`` (the
    options that change the descriptor values)."""
    # The class, not the entry-point name, identifies the code: an extractor built by hand
    # and one built by the registry share cache entries.
    cls = type(extractor)
    return {
        "class": f"{cls.__module__}.{cls.__qualname__}",
        "code_version": DESCRIPTOR_CODE_VERSION,
        "descriptor_dim": extractor.descriptor_dim,
        "weights": weights,
        "preprocess": {
            "size": extractor.input_size,
            "mean": list(mean),
            "std": list(std),
            "resize": RESIZE_MODE,
        },
        "descriptor": descriptor,
    }


class BaseExtractor(Extractor):
    """Common implementation of the :class:`Extractor` contract.

    Preprocessing is :func:`~vpcframe.extractors.preprocess.normalize_images` with
    :attr:`mean`/:attr:`std` at :attr:`input_size`. Subclasses give the weights identity and the
    descriptor options; :meth:`fingerprint` combines them with the preprocessing.
    """

    mean: ClassVar[tuple[float, float, float]] = IMAGENET_MEAN
    std: ClassVar[tuple[float, float, float]] = IMAGENET_STD

    def __init__(self, config: ExtractorConfig) -> None:
        check_construction(self, config)
        super().__init__(config)

    # -- identity -----------------------------------------------------------------------------
    @property
    def plugin_name(self) -> str:
        """The entry-point name (``config.name``), or the class name when constructed by hand."""
        return self.config.name or type(self).__name__

    def descriptor_options(self) -> dict[str, Any]:
        """JSON-able options that change the descriptor values (e.g. ``fc6_relu``)."""
        return {}

    def weights_identity(self) -> dict[str, Any]:
        """JSON-able identity of the weights the descriptor model uses."""
        raise NotImplementedError

    def fingerprint(self) -> dict[str, Any]:
        """Identity of weights, preprocessing and descriptor options (the feature-cache key)."""
        return descriptor_fingerprint(self, self.weights_identity(), self.descriptor_options(),
                                      self.mean, self.std)

    # -- tensors ------------------------------------------------------------------------------
    def preprocess(self, images: Any) -> torch.Tensor:
        """``(B, H, W, 3)`` uint8 tensor → ``(B, 3, S, S)`` float32 in channels-last memory (the
        layout extraction hands models, so nothing is copied again), ``S = input_size``, resized
        if ``H`` or ``W`` differ from ``S``, normalised with :attr:`mean`/:attr:`std`."""
        return normalize_images(images, self.input_size, self.mean, self.std, channels_last=True)

    def layer_groups(self) -> list[str]:
        """Parameter-name prefixes of the backbone from input to output, each ending with a dot.

        Freezing the parameters that start with the first ``n`` prefixes freezes the ``n``
        lowest stages (``model.frozen`` takes such prefixes).
        """
        return []

    def ensure_weights(self) -> None:
        """Resolve the weights now (read, or download when allowed), so that a missing file
        fails before any long work. Raises the errors of :mod:`vpcframe.extractors.weights`."""

