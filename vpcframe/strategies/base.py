"""Shared machinery of the built-in strategies: the count parameter ``K``, the check against
the number of images, and a template ``partition``.

The rule of ``strategy.K`` lives here, once: :class:`CountConfig` checks that it is an integer
>= 1 when the config is constructed, and :meth:`PartitionStrategy.check_inputs` checks it (and
every other count its config names in ``at_most_images``) against the number of
training images with :func:`require_at_most_images`, the public helper plugins use too.

Parameters are checked with :mod:`vpcframe.validation` under their command-line key
(``key("K") == "strategy.K"``), so every message reads e.g.
``"strategy.K must be an integer >= 1, got 0"``.
"""

from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from vpcframe.plugins.contracts import Strategy, StrategyConfig
from vpcframe.types import Poses
from vpcframe.validation import check_int, is_int

#: Prefix of every strategy parameter in Hydra / MLflow (``strategy.K``).
PREFIX = "strategy"


def key(name: str) -> str:
    """The public dotted name of a strategy parameter: ``key("K") == "strategy.K"``."""
    return f"{PREFIX}.{name}"


def require_at_most_images(name: str, value: int, n_images: int) -> None:
    """Raise ``ValueError`` if the count parameter ``value`` exceeds the number of images: the
    one rule (and message) for ``strategy.K`` and the other counts, e.g.
    ``"strategy.K must be <= the number of training images (10), got 11"``."""
    if value > n_images:
        raise ValueError(
            f"{key(name)} must be <= the number of training images ({n_images}), got {value}"
        )


@dataclass
class CountConfig(StrategyConfig):
    """Config of a strategy that targets a number of classes.

    Attributes:
        K: the requested number of classes (or of intervals, for the interval strategies),
            an integer >= 1 and at most the number of training images. Logged as ``strategy.K``.
    """

    K: int = 50
    #: Count fields that must not exceed the number of training images (a subclass adds its own).
    at_most_images: ClassVar[tuple[str, ...]] = ("K",)
    #: The parameter ``class_target`` searches, and +1: more classes as it grows.
    class_count_knob: ClassVar[tuple[str, int]] = ("K", 1)

    def __post_init__(self) -> None:
        check_int(key("K"), self.K, 1)


class PartitionStrategy(Strategy):
    """Base of the built-in strategies: input checks around :meth:`_labels`.

    :meth:`check_inputs` refuses counts above the number of images (the fields the config
    names in its ``at_most_images`` class attribute, ``("K",)`` for a :class:`CountConfig`); the
    pipeline calls it once, right after the sessions load and
    before any features are extracted. :meth:`partition` validates the poses and features
    (shape, finiteness) and calls :meth:`_labels`; the pipeline enforces the label contract on
    the result (:func:`vpcframe.plugins.contracts.check_labels`, in
    ``vpcframe/stages/partition.py``). A third-party strategy may subclass it too and implement
    only :meth:`_labels`.

    The constructor takes an instance of :attr:`config_class`, which validated its parameters
    when it was constructed (``__post_init__``).
    """

    def __init__(self, config: StrategyConfig) -> None:
        if not isinstance(config, self.config_class):
            raise TypeError(
                f"{type(self).__name__} needs a {self.config_class.__name__}, "
                f"got {type(config).__name__}"
            )
        super().__init__(config)

    def check_inputs(self, n_images: int) -> None:
        """Raise ``ValueError`` if a count of the config's ``at_most_images`` exceeds ``n_images``."""
        for name in getattr(self.config, "at_most_images", ()):
            require_at_most_images(name, getattr(self.config, name), n_images)

    def partition(self, poses: Poses, features: np.ndarray | None, seed: int) -> np.ndarray:
        """``(N,)`` int64 labels contiguous ``0..C-1``, deterministic for ``seed``.

        :meth:`check_inputs` is not repeated here: the pipeline calls it before the features
        are extracted (call it first when partitioning by hand).

        Args:
            poses: the training poses, sorted by time, N >= 1.
            features: ``(N, D)`` float appearance descriptors if :attr:`needs_features`, else
                ignored (may be ``None``).
            seed: any integer; reduced modulo 2**32 for the random generators.
        """
        n = len(poses)
        if n < 1:
            raise ValueError("a partition needs at least one training image, got 0")
        if not is_int(seed):
            raise ValueError(f"seed must be an integer, got {seed!r}")
        if not (np.all(np.isfinite(poses.xy)) and np.all(np.isfinite(poses.yaw))):
            raise ValueError("poses.xy and poses.yaw must be finite")
        if self.needs_features:
            features = _check_features(features, n)
        return self._labels(poses, features, int(seed) % (2**32))

    @abstractmethod
    def _labels(self, poses: Poses, features: np.ndarray | None, seed: int) -> np.ndarray:
        """The ``(N,)`` int64 contiguous labels; inputs are already validated, seed in [0, 2**32)."""


def _check_features(features: np.ndarray | None, n: int) -> np.ndarray:
    """``features`` as a 2-D float array with ``n`` rows (no copy when already float32)."""
    if features is None:
        raise ValueError("this strategy needs appearance features, got None")
    arr = np.asarray(features)
    if arr.ndim != 2 or arr.shape[0] != n:
        raise ValueError(f"features must have shape ({n}, D), got {arr.shape}")
    if not np.issubdtype(arr.dtype, np.floating):
        raise ValueError(f"features must be floating point, got {arr.dtype}")
    for start in range(0, n, 4096):  # in chunks: no full-size temporary
        if not np.all(np.isfinite(arr[start : start + 4096])):
            raise ValueError("features contain NaN or infinite values")
    return arr
