"""The typed contracts every plugin kind implements.

A plugin is a class registered under an entry-point group (see :mod:`vpcframe.plugins.registry`).
It declares ``config_class``, a dataclass derived from the kind's base config; the registry puts
that dataclass into Hydra's ConfigStore under the matching config group, so that
``strategy=<entry-point name>`` works with no yaml. The class is constructed with one instance of
its config (``Plugin(config)``). Parameters are validated where the config is defined, in the
config's ``__post_init__`` (the registry builds the dataclass once, with the final merged values,
``vpcframe/plugins/registry.py`` ``to_plugin_config``), raising :class:`ValueError` that names
the parameter, before any expensive work happens; ``__init__`` is for what needs more than the
values (a file that must exist, say).

A plugin class may set ``plugin_api_version`` (an int) to the
:data:`~vpcframe.plugins.version.PLUGIN_API_VERSION` it was written for; the registry then
refuses to load it under another API version.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from vpcframe.types import Poses, SessionPair


@dataclass
class PluginConfig:
    """Fields shared by every plugin config. ``name`` is the entry-point name, set by the registry."""

    name: str = ""


# --------------------------------------------------------------------------------------------
# Datasets


@dataclass
class DatasetConfig(PluginConfig):
    """Base config of dataset plugins."""


class Dataset(ABC):
    """Produces the training and test sessions of an experiment.

    Contract of :meth:`load`: both sessions' images are ``(N, image_size, image_size, 3)`` uint8,
    upright; poses sorted by time; the work (decoding, resizing, rendering) is cached under
    ``cache_dir`` so a second call with the same parameters is fast.
    """

    kind: ClassVar[str] = "dataset"
    #: The plugin API version this plugin was written for (``None``: not declared).
    plugin_api_version: ClassVar[int | None] = None
    config_class: ClassVar[type[DatasetConfig]] = DatasetConfig

    def __init__(self, config: DatasetConfig) -> None:
        self.config = config

    @abstractmethod
    def load(self, image_size: int, cache_dir: Path) -> SessionPair:
        """Load (or build) the sessions at ``image_size`` × ``image_size`` pixels."""


# --------------------------------------------------------------------------------------------
# Strategies


@dataclass
class StrategyConfig(PluginConfig):
    """Base config of partitioning strategies."""


class Strategy(ABC):
    """Partitions the training session into place classes.

    Contract of :meth:`partition`: returns an ``(N,)`` integer array (any integer dtype; the
    pipeline casts it to int64) with one label per training image (in the session's time
    order), labels contiguous ``0..n_classes-1``, deterministic for a given ``seed``. The
    pipeline enforces it with :func:`check_labels`; a strategy may call it too. ``features``
    is ``(N, D)`` float32 when :attr:`needs_features` is true and ``None`` otherwise.
    """

    kind: ClassVar[str] = "strategy"
    #: The plugin API version this plugin was written for (``None``: not declared).
    plugin_api_version: ClassVar[int | None] = None
    config_class: ClassVar[type[StrategyConfig]] = StrategyConfig
    #: Whether :meth:`partition` needs appearance descriptors; the pipeline extracts them only then.
    needs_features: ClassVar[bool] = False

    def __init__(self, config: StrategyConfig) -> None:
        self.config = config

    def check_inputs(self, n_images: int) -> None:
        """Raise :class:`ValueError` naming the parameter if it cannot work on ``n_images``.

        Called by the pipeline right after the sessions load, before any features are computed.
        """

    @abstractmethod
    def partition(self, poses: Poses, features: np.ndarray | None, seed: int) -> np.ndarray:
        """Return the ``(N,)`` integer labels of the training images, contiguous from 0."""


def check_labels(labels: Any, n_images: int, strategy_name: str) -> np.ndarray:
    """Enforce the strategy contract (see :class:`Strategy`) and return the labels as int64.

    Args:
        labels: what :meth:`Strategy.partition` returned.
        n_images: the number of training images N.
        strategy_name: the strategy's entry-point name, for the message.

    Returns:
        ``(N,)`` int64 labels (a copy only when the dtype was not int64).

    Raises:
        RuntimeError: naming the strategy and the breach (wrong shape, not integers, not
            contiguous from 0). A breach is a bug in the strategy, not bad user input.
    """
    arr = np.asarray(labels)
    if arr.shape != (n_images,):
        raise RuntimeError(f"strategy {strategy_name!r} returned labels of shape {arr.shape}, "
                           f"expected ({n_images},)")
    if not np.issubdtype(arr.dtype, np.integer):
        raise RuntimeError(f"strategy {strategy_name!r} returned {arr.dtype} labels, "
                           "expected integers")
    arr = arr.astype(np.int64, copy=False)
    if n_images == 0:
        return arr
    present = np.unique(arr)
    if present[0] != 0 or present[-1] != len(present) - 1:
        raise RuntimeError(f"strategy {strategy_name!r} returned labels that are not contiguous "
                           f"from 0 (min {present[0]}, max {present[-1]}, {len(present)} distinct)")
    return arr


# --------------------------------------------------------------------------------------------
# Extractors


@dataclass
class ExtractorConfig(PluginConfig):
    """Base config of feature extractors.

    ``weights``: ``"imagenet"`` (pretrained), ``"path"`` (load ``weights_path``, a state dict) or
    ``"none"`` (random initialisation); which ones a given extractor accepts is its own business.
    ``image_size``: side in pixels of the square images the extractor expects.
    """

    weights: str = "imagenet"
    weights_path: str | None = None
    image_size: int = 128


class Extractor(ABC):
    """A pretrained CNN (or a classical descriptor) that gives appearance descriptors and a
    backbone to fine-tune.

    Tensors: images enter as ``(B, H, W, 3)`` uint8 (``H = W = input_size``); :meth:`preprocess`
    turns them into ``(B, 3, H, W)`` float32 normalised as the network expects. The descriptor
    model maps that to ``(B, descriptor_dim)`` float32; the backbone to ``(B, backbone_dim)``.
    """

    kind: ClassVar[str] = "extractor"
    #: The plugin API version this plugin was written for (``None``: not declared).
    plugin_api_version: ClassVar[int | None] = None
    config_class: ClassVar[type[ExtractorConfig]] = ExtractorConfig

    def __init__(self, config: ExtractorConfig) -> None:
        self.config = config

    @property
    def input_size(self) -> int:
        """Side in pixels of the square images this extractor wants (datasets load at it)."""
        return int(self.config.image_size)

    @property
    @abstractmethod
    def descriptor_dim(self) -> int:
        """Length D of one appearance descriptor."""

    @abstractmethod
    def preprocess(self, images: Any) -> Any:
        """``(B, H, W, 3)`` uint8 torch tensor → ``(B, 3, H, W)`` float32 normalised tensor."""

    @abstractmethod
    def build_descriptor_model(self) -> Any:
        """A ``torch.nn.Module`` mapping preprocessed ``(B, 3, H, W)`` → ``(B, D)`` descriptors."""

    @abstractmethod
    def build_backbone(self) -> tuple[Any, int]:
        """A fresh ``(module, F)``: the module maps preprocessed images to ``(B, F)`` features,
        with pretrained weights loaded; the Lightning module adds a new K-way head on top."""

    @abstractmethod
    def fingerprint(self) -> dict[str, Any]:
        """JSON-able identity of the weights and preprocessing, for the feature cache key."""

    def ensure_weights(self) -> None:
        """Fail now, with a message that says how to supply them, if the weights cannot be had.

        The default has nothing to check.
        """

    def check_weights(self) -> None:
        """Fail now, as :meth:`ensure_weights` would, if the weights cannot be had; cheap where
        it can be (a weights file that exists is read at its first use, not here).

        Every run calls it before any data is loaded (``vpcframe/config/run.py``), before torch
        is imported. The default calls :meth:`ensure_weights`.
        """
        self.ensure_weights()


# --------------------------------------------------------------------------------------------
# Metrics


@dataclass
class MetricConfig(PluginConfig):
    """Base config of metrics."""


@dataclass(frozen=True)
class EvalContext:
    """Everything a metric may look at, for one evaluated partition.

    Attributes:
        logits: ``(M, C)`` float32 classifier scores for every test image (valid or not).
        gt_labels: ``(M,)`` int64 ground-truth class of each test image, ``-1`` where invalid.
        class_sizes: ``(C,)`` int64 number of training images in each class.
        train_xy: ``(N, 2)`` float64 metres, training image positions.
        train_labels: ``(N,)`` int64 class of each training image.
        test_xy: ``(M, 2)`` float64 metres, true test image positions.
    """

    logits: np.ndarray
    gt_labels: np.ndarray
    class_sizes: np.ndarray
    train_xy: np.ndarray
    train_labels: np.ndarray
    test_xy: np.ndarray
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def valid(self) -> np.ndarray:
        """``(M,)`` bool mask of the valid test images (the set V of the spec)."""
        return self.gt_labels >= 0


@dataclass(frozen=True)
class MetricDisplay:
    """How ``vpcframe-report`` shows one metric value.

    Attributes:
        title: column title in report.md (e.g. ``"top-3 SR"``).
        unit: ``"share"`` (a value in [0, 1], written as a percentage), ``"count"``,
            ``"metres"`` (written with `` m``) or ``"value"`` (a plain number).
        digits: decimals written (of the percentage for shares).
        label: axis label of its plots (default: the title).
        better: ``"higher"`` or ``"lower"`` (which way the value improves), or ``""`` (neither:
            a count, say). The report marks the best value of the column; ``tracking.objective``
            set to this key is negated when lower is better, so sweepers always maximise.
    """

    title: str
    unit: str = "value"
    digits: int = 2
    label: str = ""
    better: str = ""

    UNITS: ClassVar[tuple[str, ...]] = ("share", "count", "metres", "value")
    DIRECTIONS: ClassVar[tuple[str, ...]] = ("higher", "lower", "")

    def __post_init__(self) -> None:
        if self.unit not in self.UNITS:
            raise ValueError(f"MetricDisplay.unit must be one of {', '.join(self.UNITS)}, "
                             f"got {self.unit!r}")
        if isinstance(self.digits, bool) or not isinstance(self.digits, int) or self.digits < 0:
            raise ValueError(f"MetricDisplay.digits must be an integer >= 0, got {self.digits!r}")
        if self.better not in self.DIRECTIONS:
            raise ValueError(f"MetricDisplay.better must be 'higher', 'lower' or '', "
                             f"got {self.better!r}")


class Metric(ABC):
    """Scores a classifier on the test session.

    :meth:`compute` returns metric values keyed by their short name (e.g. ``"sr_top1"``); the
    pipeline logs them as ``test/<name>``. Invalid test images (``gt_labels == -1``) are left
    out of every score. :meth:`display` tells the report how to show each of those names.
    """

    kind: ClassVar[str] = "metric"
    #: The plugin API version this plugin was written for (``None``: not declared).
    plugin_api_version: ClassVar[int | None] = None
    config_class: ClassVar[type[MetricConfig]] = MetricConfig

    def __init__(self, config: MetricConfig) -> None:
        self.config = config

    @abstractmethod
    def compute(self, ctx: EvalContext) -> dict[str, float]:
        """Metric values for ``ctx``."""

    @classmethod
    def display(cls, key: str) -> MetricDisplay | None:
        """How the report shows the value ``key`` (a name :meth:`compute` returns, without
        ``test/``), or ``None`` for a key this metric does not produce. The default shows
        nothing special: the report then titles the column ``key`` and writes 4 significant
        digits. A class method, so the report can call it without a config."""
        return None


#: Base class of each plugin kind, by kind name.
PLUGIN_BASES: dict[str, type] = {
    "dataset": Dataset,
    "strategy": Strategy,
    "extractor": Extractor,
    "metric": Metric,
}
