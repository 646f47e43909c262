"""Shared machinery of the built-in strategies: parameter checks and a template ``partition``.

Every parameter error is a :class:`ValueError` whose message starts with the dotted key users
type on the command line (``strategy.K``) and says what was expected, e.g.
``"strategy.K must be an integer >= 1, got 0"``.
"""

from __future__ import annotations

import numbers
from abc import abstractmethod
from dataclasses import dataclass
from typing import Any, Iterable

import numpy as np

from vpcframe.plugins.contracts import Strategy, StrategyConfig
from vpcframe.strategies.labels import check_labels
from vpcframe.types import Poses

#: Prefix of every strategy parameter in Hydra / MLflow (``strategy.K``).
PREFIX = "strategy"


def key(name: str) -> str:
    """The public dotted name of a strategy parameter: ``key("K") == "strategy.K"``."""
    return f"{PREFIX}.{name}"


def _is_int(value: Any) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def _is_real(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def require_int(name: str, value: Any, minimum: int | None = None, maximum: int | None = None) -> None:
    """Raise ``ValueError`` unless ``value`` is an integer in ``[minimum, maximum]``."""
    bounds = []
    if minimum is not None:
        bounds.append(f">= {minimum}")
    if maximum is not None:
        bounds.append(f"<= {maximum}")
    expected = "an integer" + (" " + " and ".join(bounds) if bounds else "")
    if not _is_int(value):
        raise ValueError(f"{key(name)} must be {expected}, got {value!r}")
    if (minimum is not None and value < minimum) or (maximum is not None and value > maximum):
        raise ValueError(f"{key(name)} must be {expected}, got {value!r}")


def require_optional_int(name: str, value: Any, minimum: int) -> None:
    """Like :func:`require_int` but ``None`` is allowed (meaning "off")."""
    if value is None:
        return
    if not _is_int(value) or value < minimum:
        raise ValueError(f"{key(name)} must be null or an integer >= {minimum}, got {value!r}")


def require_real(
    name: str,
    value: Any,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = True,
    high_open: bool = False,
) -> None:
    """Raise ``ValueError`` unless ``value`` is a finite real number in the given interval.

    The interval is ``(low, high]`` by default; ``low_open``/``high_open`` choose the brackets and
    ``None`` leaves a side unbounded.
    """
    left = "(" if low_open else "["
    right = ")" if high_open else "]"
    lo = "-inf" if low is None else f"{low:g}"
    hi = "inf" if high is None else f"{high:g}"
    expected = f"a finite number in {left}{lo}, {hi}{right}"
    ok = _is_real(value) and np.isfinite(float(value))
    if ok and low is not None:
        ok = value > low if low_open else value >= low
    if ok and high is not None:
        ok = value < high if high_open else value <= high
    if not ok:
        raise ValueError(f"{key(name)} must be {expected}, got {value!r}")


def require_choice(name: str, value: Any, choices: Iterable[str]) -> None:
    """Raise ``ValueError`` unless ``value`` is one of ``choices``."""
    options = list(choices)
    if value not in options:
        raise ValueError(f"{key(name)} must be one of {', '.join(map(repr, options))}, got {value!r}")


def require_at_most_images(name: str, value: int, n_images: int) -> None:
    """Raise ``ValueError`` if the count parameter ``value`` exceeds the number of images."""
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

    def __post_init__(self) -> None:
        require_int("K", self.K, minimum=1)


class PartitionStrategy(Strategy):
    """Base of the built-in strategies: checks inputs and output around :meth:`_labels`.

    :meth:`partition` validates the poses and features (shape, finiteness), calls
    :meth:`check_inputs`, then :meth:`_labels`, and verifies that the result honours the
    contract (``(N,)`` int64, contiguous ``0..C-1``). A third-party strategy may subclass it
    too and implement only :meth:`_labels`.

    The constructor takes an instance of :attr:`config_class` and (re)runs its
    ``__post_init__`` checks, so a config mutated after creation is still validated up front.
    """

    def __init__(self, config: StrategyConfig) -> None:
        if not isinstance(config, self.config_class):
            raise TypeError(
                f"{type(self).__name__} needs a {self.config_class.__name__}, "
                f"got {type(config).__name__}"
            )
        post_init = getattr(config, "__post_init__", None)
        if post_init is not None:
            post_init()
        super().__init__(config)

    def partition(self, poses: Poses, features: np.ndarray | None, seed: int) -> np.ndarray:
        """``(N,)`` int64 labels contiguous ``0..C-1``, deterministic for ``seed``.

        Args:
            poses: the training poses, sorted by time, N >= 1.
            features: ``(N, D)`` float appearance descriptors if :attr:`needs_features`, else
                ignored (may be ``None``).
            seed: any integer; reduced modulo 2**32 for the random generators.
        """
        n = len(poses)
        if n < 1:
            raise ValueError("a partition needs at least one training image, got 0")
        if not _is_int(seed):
            raise ValueError(f"seed must be an integer, got {seed!r}")
        self.check_inputs(n)
        if not (np.all(np.isfinite(poses.xy)) and np.all(np.isfinite(poses.yaw))):
            raise ValueError("poses.xy and poses.yaw must be finite")
        if self.needs_features:
            features = _check_features(features, n)
        labels = self._labels(poses, features, int(seed) % (2**32))
        check_labels(labels, n)
        return labels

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
