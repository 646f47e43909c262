"""Typed schemas of the non-plugin config sections. They are stored in Hydra's ConfigStore as
``vpcframe_schema`` (the base of ``conf/config.yaml``), so a mistyped key or a wrong type fails
when the config is composed, before anything runs.

Each section also checks its values on construction (``__post_init__``), with messages that name
the command-line key (``"data.batch_size must be an integer >= 1, got 0"``). Hydra's node becomes
the dataclass through ``OmegaConf.to_object``, which calls the constructor with the final, merged
values (``vpcframe/config/run.py`` ``load_run``), so a bad override fails there, before any work.

A key whose value changes no result (where outputs go, how fast a run goes, what it draws) is
declared so once, as field metadata (:func:`neutral`): the config hash of ``skip_completed`` and
``resume`` (``vpcframe/config/digest.py``) and the report's averaging (``vpcframe/report/table.py``)
both read :func:`result_neutral_keys`. A new section is a dataclass here and a field of
:class:`RootConfig` (docs/ARCHITECTURE.md, "Adding a config section").
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional

from vpcframe.config.objective import parse_objective
from vpcframe.features.engine import ENGINES
from vpcframe.groundtruth import check_gt_bounds
from vpcframe.validation import (
    check_bool,
    check_choice,
    check_int,
    check_optional_int,
    check_real,
    check_seed,
    check_val_fraction,
)

#: Values of ``model.optimizer`` and ``model.scheduler``.
OPTIMIZERS = ("adamw", "adam", "sgd")
SCHEDULERS = ("cosine", "step", "none")
#: Field metadata key of a result-neutral key (:func:`neutral`).
RESULT_NEUTRAL = "vpcframe.result_neutral"


class Section:
    """Base of the config sections: mutable while Hydra and OmegaConf build it, frozen by
    :meth:`freeze` once validated (the run object, ``vpcframe/config/run.py``). Hydra cannot
    compose onto ``frozen=True`` dataclasses, hence a flag rather than the dataclass option."""

    _frozen = False

    def __setattr__(self, name: str, value: Any) -> None:
        if self._frozen:
            raise dataclasses.FrozenInstanceError(
                f"cannot assign to field {name!r}: the run's config is validated and frozen")
        object.__setattr__(self, name, value)

    def freeze(self) -> None:
        """Freeze this section and the sections it holds."""
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            if isinstance(value, Section):
                value.freeze()
        object.__setattr__(self, "_frozen", True)


def neutral(default: Any = dataclasses.MISSING, **kwargs: Any) -> Any:
    """A dataclass field whose value changes no result: left out of the config hash
    (``skip_completed``, ``resume``) and averaged over by the report."""
    return field(default=default, metadata={RESULT_NEUTRAL: True}, **kwargs)


def result_neutral_keys(cls: type | None = None, prefix: str = "") -> tuple[str, ...]:
    """The dotted keys of ``cls`` (default :class:`RootConfig`) declared with :func:`neutral`,
    a whole section as its name (``"paths"``, ``"trainer.num_threads"``, ...)."""
    keys: list[str] = []
    for f in dataclasses.fields(cls or RootConfig):
        if f.metadata.get(RESULT_NEUTRAL):
            keys.append(prefix + f.name)
        elif isinstance(f.default_factory, type) and dataclasses.is_dataclass(f.default_factory):
            keys.extend(result_neutral_keys(f.default_factory, f"{prefix}{f.name}."))
    return tuple(keys)


@dataclass
class PathsConfig(Section):
    """Where runs write. ``outputs`` is relative to the folder the command runs from."""

    outputs: str = "outputs"
    #: Shared, content-addressed caches (generated worlds, decoded images, features).
    cache: str = "${paths.outputs}/cache"

    def __post_init__(self) -> None:
        for key in ("outputs", "cache"):
            value = getattr(self, key)
            if not isinstance(value, str) or not value.strip():
                raise ValueError(f"paths.{key} must be a folder path, got {value!r}")


@dataclass
class TrackingConfig(Section):
    """MLflow tracking. ``uri`` defaults to ``$MLFLOW_TRACKING_URI`` when set, else a SQLite
    file ``mlflow.db`` under ``paths.outputs``."""

    uri: str = "${oc.env:MLFLOW_TRACKING_URI,${vpc.sqlite_uri:${paths.outputs}/mlflow.db}}"
    experiment: str = "vpcframe"
    #: Run name; ``None`` gives ``"<strategy> K=<K> [<swept key>=<value> ...] seed=<seed>"``
    #: (in a sweep every swept key; in a single run the strategy params set on the command line).
    run_name: Optional[str] = None
    #: Where a newly created experiment stores its runs' artifacts (config, partition, plots):
    #: a path or a URI (``s3://...``). ``None``: ``mlartifacts/<experiment>`` beside a local
    #: SQLite database, the server's default for any other store. MLflow fixes it per
    #: experiment when the experiment is created.
    artifact_location: Optional[str] = None
    #: Skip a job whose resolved config already has a FINISHED run in the experiment (its
    #: metrics are returned to the sweeper): rerun an interrupted sweep's command to resume it.
    #: See ``vpcframe/tracking/completed.py`` for what the config comparison leaves out.
    skip_completed: bool = False
    #: The value a job returns to a Hydra sweeper (always maximised): a logged metric key,
    #: negated when its metric declares lower is better (``test/loss``); ``-`` in front negates.
    objective: str = "test/sr_top5"
    #: At the end of a multirun, make ``vpcframe-report``'s table of the sweep's runs and log it
    #: to the sweep's parent run under ``report/`` (files also in ``<sweep dir>/report``).
    report_at_end: bool = False
    #: ``--group-by`` keys of that report (mean ± std over the other runs, e.g. the seeds).
    report_group_by: List[str] = field(default_factory=lambda: ["strategy"])
    #: Log the fine-tuned classifier as an MLflow pyfunc model (``runs:/<id>/model``, also
    #: ``<job dir>/model``), see docs/PREDICT.md.
    log_model: bool = True
    #: Register that model under this name in the MLflow model registry (``None``: don't).
    register_model: Optional[str] = None
    #: Seconds a job waits for a tracking server that stopped answering before it ends with
    #: one line, its remaining records kept for ``vpcframe-sync`` (``null``: MLflow's own
    #: retries, minutes). See ``vpcframe/tracking/offline.py``.
    server_timeout_s: Optional[float] = 60.0

    def __post_init__(self) -> None:
        """``report_group_by``'s keys are checked against the report's columns when a sweep
        starts (``vpcframe/tracking/sweep.py``)."""
        for key in ("uri", "experiment"):
            value = getattr(self, key)
            if not isinstance(value, str) or not value.strip():
                raise ValueError(f"tracking.{key} must be a non-empty string, got {value!r}")
        for key in ("skip_completed", "report_at_end"):
            check_bool(f"tracking.{key}", getattr(self, key))
        parse_objective(self.objective)
        if self.server_timeout_s is not None:
            check_real("tracking.server_timeout_s", self.server_timeout_s, 1.0)


@dataclass
class GroundTruthConfig(Section):
    """Ground truth of a test image (docs/METHOD.md, section 3): heading within
    ``max_heading_deg`` degrees, then the nearest training image, valid if within
    ``max_distance_m`` metres."""

    max_heading_deg: float = 20.0
    max_distance_m: float = 18.0

    def __post_init__(self) -> None:
        check_gt_bounds(self.max_heading_deg, self.max_distance_m)



@dataclass
class DataConfig(Section):
    """How the labelled images are fed to Lightning."""

    batch_size: int = 32
    #: Images per forward pass of test inference (32: within ~5 % of the best batch size for
    #: every network, engine and thread count of bench/inference.md).
    eval_batch_size: int = neutral(32)
    num_workers: int = neutral(0)
    #: Share of the training images held out (seeded) for ``val/`` curves and checkpointing.
    val_fraction: float = 0.1
    #: Photometric + small-shift augmentation of training batches.
    augment: bool = True
    #: Batch size of appearance-feature extraction (see ``eval_batch_size``).
    feature_batch_size: int = neutral(32)

    def __post_init__(self) -> None:
        check_int("data.batch_size", self.batch_size, 1)
        check_int("data.eval_batch_size", self.eval_batch_size, 1)
        check_int("data.feature_batch_size", self.feature_batch_size, 1)
        check_int("data.num_workers", self.num_workers, 0)
        check_val_fraction(self.val_fraction)
        check_bool("data.augment", self.augment)



@dataclass
class ModelConfig(Section):
    """The classifier: the extractor's pretrained backbone plus a new K-way linear head."""

    optimizer: str = "adamw"  # adamw | adam | sgd
    lr: float = 1e-3
    #: Learning rate of the backbone as a multiple of ``lr`` (the new head always uses ``lr``).
    backbone_lr_scale: float = 1.0
    weight_decay: float = 1e-4
    momentum: float = 0.9  # sgd only
    scheduler: str = "cosine"  # cosine | step | none
    step_size_epochs: int = 10  # step only
    gamma: float = 0.1  # step only
    label_smoothing: float = 0.0
    #: Freeze the whole backbone (train the head only).
    freeze_backbone: bool = False
    #: Backbone parameter-name prefixes to freeze (e.g. ``[_conv_stem, _bn0, _blocks.0.]``).
    frozen: List[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        check_choice("model.optimizer", self.optimizer, OPTIMIZERS)
        check_choice("model.scheduler", self.scheduler, SCHEDULERS)
        check_real("model.lr", self.lr, 0.0, low_open=True)
        check_real("model.backbone_lr_scale", self.backbone_lr_scale, 0.0)
        check_real("model.weight_decay", self.weight_decay, 0.0)
        check_real("model.momentum", self.momentum, 0.0, 1.0, high_open=True)
        check_real("model.label_smoothing", self.label_smoothing, 0.0, 1.0, high_open=True)
        check_int("model.step_size_epochs", self.step_size_epochs, 1)
        check_real("model.gamma", self.gamma, 0.0, 1.0, low_open=True)
        check_bool("model.freeze_backbone", self.freeze_backbone)
        if not all(isinstance(prefix, str) and prefix for prefix in self.frozen):
            raise ValueError(f"model.frozen must be a list of non-empty parameter-name prefixes, "
                             f"got {list(self.frozen)!r}")


#: ``trainer.allocator`` values (vpcframe/training/allocator.py).
ALLOCATOR_POLICIES = ("auto", "system")


@dataclass
class TrainerConfig(Section):
    """Arguments of ``pytorch_lightning.Trainer`` (the ``trainer`` config group sets presets)."""

    #: ``cpu``, ``gpu``, ``auto``, ...; with ``devices``, ``strategy`` and ``precision``, passed
    #: to Lightning unchanged (Lightning checks them when the trainer is built).
    accelerator: str = "cpu"
    #: Number of devices (or a list of device ids).
    devices: Any = 1
    #: Lightning's distribution strategy (``auto``, ``ddp``, ...), not the partitioning one.
    strategy: str = "auto"
    #: ``32-true``, ``16-mixed``, ``bf16-mixed``, ...
    precision: str = "32-true"
    #: Epochs of fine-tuning (integer >= 1).
    max_epochs: int = 1
    #: Fraction of the training batches used per epoch, in (0, 1] (for quick checks).
    limit_train_batches: float = 1.0
    log_every_n_steps: int = neutral(10)
    gradient_clip_val: Optional[float] = None
    deterministic: bool = False
    enable_progress_bar: bool = neutral(True)
    #: CPU threads torch may use in this process (intra-op, ``torch.set_num_threads``) for the
    #: whole run: extraction, training, inference. ``None`` keeps torch's default (one per
    #: core). On a shared or busy machine fewer threads are often faster (BENCHMARKS.md).
    num_threads: Optional[int] = neutral(None)
    #: What runs the forward passes without gradients (descriptors, test logits): ``auto``
    #: (ONNX Runtime on a CPU for 512 images or more, when installed; ~3× eager torch), ``torch``
    #: or ``onnxruntime``. See ``vpcframe/features/engine.py``; logits agree to ~1e-6.
    inference_engine: str = neutral("auto")
    #: The C allocator policy of the job's process: ``auto`` (on glibc, freed buffers stay
    #: mapped, so a training step does not page-fault its activations in again; ~0.8× the
    #: step time) or ``system``. See ``vpcframe/training/allocator.py``.
    allocator: str = neutral("auto")
    #: Save a resume checkpoint every this many optimizer steps (``None``: only when ``fit``
    #: is interrupted). See ``vpcframe/training/checkpoints.py``.
    checkpoint_every_n_steps: Optional[int] = neutral(None)
    #: Start ``fit`` from a checkpoint: ``auto`` (the resume checkpoint of an interrupted run
    #: of the same config, if any) or a ``.ckpt`` file. ``None``: from scratch.
    ckpt_path: Optional[str] = neutral(None)

    def __post_init__(self) -> None:
        """Keys passed through to Lightning unchanged (``accelerator``, ``devices``,
        ``strategy``, ``precision``) are left for Lightning to check when the trainer is built."""
        check_int("trainer.max_epochs", self.max_epochs, 1)
        check_real("trainer.limit_train_batches", self.limit_train_batches, 0.0, 1.0, low_open=True)
        check_int("trainer.log_every_n_steps", self.log_every_n_steps, 1)
        if self.gradient_clip_val is not None:
            check_real("trainer.gradient_clip_val", self.gradient_clip_val, 0.0)
        check_bool("trainer.deterministic", self.deterministic)
        check_bool("trainer.enable_progress_bar", self.enable_progress_bar)
        check_optional_int("trainer.num_threads", self.num_threads, 1)
        check_choice("trainer.inference_engine", self.inference_engine, ENGINES)
        check_choice("trainer.allocator", self.allocator, ALLOCATOR_POLICIES)
        check_optional_int("trainer.checkpoint_every_n_steps", self.checkpoint_every_n_steps, 1)
        if self.ckpt_path is not None and self.ckpt_path != "auto" and not Path(self.ckpt_path).is_file():
            raise ValueError(f"trainer.ckpt_path must be 'auto' or an existing checkpoint file, got "
                             f"{self.ckpt_path!r} (no such file)")


@dataclass
class PlotsConfig(Section):
    """Pictures of the run (partition map, evaluation plots), written and logged."""

    enabled: bool = True
    #: Number of classes shown in the class gallery (a seeded random sample).
    gallery_classes: int = 16

    def __post_init__(self) -> None:
        check_bool("plots.enabled", self.enabled)
        check_int("plots.gallery_classes", self.gallery_classes, 1)


@dataclass
class DiscoveryConfig(Section):
    """Iterative place discovery (docs/discovery.md): ``rounds`` rounds of partition →
    fine-tune → evaluate; round r >= 2 partitions with the descriptors of round r-1's
    fine-tuned backbone. ``rounds=1`` is the single-round experiment."""

    #: Number of rounds (integer >= 1). Above 1 the strategy must use features.
    rounds: int = 1
    #: Round r >= 2 fine-tunes starting from round r-1's backbone (``true``) or from the
    #: extractor's pretrained weights (``false``); the head is always new.
    warm_start: bool = False

    def __post_init__(self) -> None:
        """Ranges only; whether the strategy can run several rounds is checked with the strategy
        (``vpcframe/config/run.py`` ``check_rounds``)."""
        check_int("discovery.rounds", self.rounds, 1)
        check_bool("discovery.warm_start", self.warm_start)


@dataclass
class PluginsConfig(Section):
    """Plugin selection (docs/PLUGINS.md). ``disable``: distributions whose plugins are switched
    off, as ``$VPCFRAME_DISABLE_PLUGINS`` does; read from the command line before Hydra composes
    (``vpcframe/config/plugin_overrides.py``), so set it there, not in a yaml."""

    disable: List[str] = field(default_factory=list)


@dataclass
class RootConfig(Section):
    """The whole composed config (``vpcframe --cfg job`` prints it)."""

    #: Seeds Lightning (and its workers), the partition and the plots' samples.
    seed: int = 0
    #: Continue an interrupted run of the same config (same as ``trainer.ckpt_path=auto``).
    resume: bool = neutral(False)
    paths: PathsConfig = neutral(default_factory=PathsConfig)
    tracking: TrackingConfig = neutral(default_factory=TrackingConfig)
    gt: GroundTruthConfig = field(default_factory=GroundTruthConfig)
    data: DataConfig = field(default_factory=DataConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    trainer: TrainerConfig = field(default_factory=TrainerConfig)
    plots: PlotsConfig = neutral(default_factory=PlotsConfig)
    discovery: DiscoveryConfig = field(default_factory=DiscoveryConfig)
    #: Which plugins are switched off changes no result of a run that runs (#24).
    plugins: PluginsConfig = neutral(default_factory=PluginsConfig)  # plugins team's hook (#24)
    # class_target.*: run the strategy at a number of classes; typed and checked by
    # vpcframe.strategies.class_target.ClassTargetConfig (kept out of this module's imports).
    class_target: Dict[str, Any] = field(default_factory=lambda: {
        "n_classes": None, "tolerance": 0.02, "max_partitions": 12, "param": None})
    # Plugin sections: their schema is the plugin's own dataclass, chosen by the config group.
    dataset: Any = None
    strategy: Any = None
    extractor: Any = None
    metrics: Dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        """The sections check themselves; plugin sections are checked by their plugins."""
        check_seed("seed", self.seed)  # NumPy's range
        check_bool("resume", self.resume)
