"""Typed schemas of the non-plugin config sections. They are stored in Hydra's ConfigStore as
``vpcframe_schema`` (the base of ``conf/config.yaml``), so a mistyped key or a wrong type fails
when the config is composed, before anything runs.

Each section also checks its values on construction (``__post_init__``), with messages that name
the command-line key (``"data.batch_size must be an integer >= 1, got 0"``). Hydra's node becomes
the dataclass through ``OmegaConf.to_object``, which calls the constructor with the final, merged
values (``vpcframe/pipeline.py`` ``build_parts``), so a bad override fails there, before any work.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional

from vpcframe.validation import check_bool, check_choice, check_int, check_optional_int, check_real

#: Values of ``model.optimizer`` and ``model.scheduler``.
OPTIMIZERS = ("adamw", "adam", "sgd")
SCHEDULERS = ("cosine", "step", "none")


@dataclass
class PathsConfig:
    """Where runs write. ``outputs`` is relative to the folder the command runs from."""

    outputs: str = "outputs"
    #: Shared, content-addressed caches (generated worlds, decoded images, features).
    cache: str = "${paths.outputs}/cache"


@dataclass
class TrackingConfig:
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


@dataclass
class GroundTruthConfig:
    """Ground truth of a test image (docs/METHOD.md, section 3): heading within
    ``max_heading_deg`` degrees, then the nearest training image, valid if within
    ``max_distance_m`` metres."""

    max_heading_deg: float = 20.0
    max_distance_m: float = 18.0

    def __post_init__(self) -> None:
        check_gt_bounds(self.max_heading_deg, self.max_distance_m)


def check_gt_bounds(max_heading_deg: Any, max_distance_m: Any) -> tuple[float, float]:
    """The ground-truth bounds as floats: ``max_heading_deg`` in [0, 180] (a heading difference
    is folded into [0°, 180°], docs/METHOD.md section 2), ``max_distance_m`` > 0 metres.

    The one rule for both bounds, used by :class:`GroundTruthConfig` and by
    ``vpcframe/groundtruth.py`` ``match_to_training``. Raises ``ValueError`` naming ``gt.<key>``.
    """
    return (check_real("gt.max_heading_deg", max_heading_deg, 0.0, 180.0),
            check_real("gt.max_distance_m", max_distance_m, 0.0, low_open=True))


@dataclass
class DataConfig:
    """How the labelled images are fed to Lightning."""

    batch_size: int = 32
    eval_batch_size: int = 128
    num_workers: int = 0
    #: Share of the training images held out (seeded) for ``val/`` curves and checkpointing.
    val_fraction: float = 0.1
    #: Photometric + small-shift augmentation of training batches.
    augment: bool = True
    #: Batch size of appearance-feature extraction.
    feature_batch_size: int = 64

    def __post_init__(self) -> None:
        check_int("data.batch_size", self.batch_size, 1)
        check_int("data.eval_batch_size", self.eval_batch_size, 1)
        check_int("data.feature_batch_size", self.feature_batch_size, 1)
        check_int("data.num_workers", self.num_workers, 0)
        check_val_fraction(self.val_fraction)
        check_bool("data.augment", self.augment)


def check_val_fraction(value: Any) -> float:
    """``data.val_fraction`` as a float in [0, 1) (the share of training images held out)."""
    return check_real("data.val_fraction", value, 0.0, 1.0, high_open=True)


@dataclass
class ModelConfig:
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


@dataclass
class TrainerConfig:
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
    log_every_n_steps: int = 10
    gradient_clip_val: Optional[float] = None
    deterministic: bool = False
    enable_progress_bar: bool = True
    #: CPU threads torch may use in this process (intra-op, ``torch.set_num_threads``) for the
    #: whole run: extraction, training, inference. ``None`` keeps torch's default (one per
    #: core). On a shared or busy machine fewer threads are often faster (BENCHMARKS.md).
    num_threads: Optional[int] = None
    #: Save a resume checkpoint every this many optimizer steps (``None``: only when ``fit``
    #: is interrupted). See ``vpcframe/training/checkpoints.py``.
    checkpoint_every_n_steps: Optional[int] = None
    #: Start ``fit`` from a checkpoint: ``auto`` (the resume checkpoint of an interrupted run
    #: of the same config, if any) or a ``.ckpt`` file. ``None``: from scratch.
    ckpt_path: Optional[str] = None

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
        check_optional_int("trainer.checkpoint_every_n_steps", self.checkpoint_every_n_steps, 1)
        if self.ckpt_path is not None and self.ckpt_path != "auto" and not Path(self.ckpt_path).is_file():
            raise ValueError(f"trainer.ckpt_path must be 'auto' or an existing checkpoint file, got "
                             f"{self.ckpt_path!r} (no such file)")


@dataclass
class PlotsConfig:
    """Pictures of the run (partition map, evaluation plots), written and logged."""

    enabled: bool = True
    #: Number of classes shown in the class gallery (a seeded random sample).
    gallery_classes: int = 16


@dataclass
class DiscoveryConfig:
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
        (``vpcframe/discovery/options.py``)."""
        check_int("discovery.rounds", self.rounds, 1)
        check_bool("discovery.warm_start", self.warm_start)


@dataclass
class PluginsConfig:
    """Plugin selection (docs/PLUGINS.md). ``disable``: distributions whose plugins are switched
    off, as ``$VPCFRAME_DISABLE_PLUGINS`` does; read from the command line before Hydra composes
    (``vpcframe/config/plugin_overrides.py``), so set it there, not in a yaml."""

    disable: List[str] = field(default_factory=list)


@dataclass
class RootConfig:
    """The whole composed config (``vpcframe --cfg job`` prints it)."""

    seed: int = 0
    #: Continue an interrupted run of the same config (same as ``trainer.ckpt_path=auto``).
    resume: bool = False
    paths: PathsConfig = field(default_factory=PathsConfig)
    tracking: TrackingConfig = field(default_factory=TrackingConfig)
    gt: GroundTruthConfig = field(default_factory=GroundTruthConfig)
    data: DataConfig = field(default_factory=DataConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    trainer: TrainerConfig = field(default_factory=TrainerConfig)
    plots: PlotsConfig = field(default_factory=PlotsConfig)
    discovery: DiscoveryConfig = field(default_factory=DiscoveryConfig)
    plugins: PluginsConfig = field(default_factory=PluginsConfig)  # plugins team's hook (#24)
    # class_target.*: run the strategy at a number of classes; typed and checked by
    # vpcframe.strategies.class_target.ClassTargetConfig (kept out of this module's imports).
    class_target: Dict[str, Any] = field(default_factory=lambda: {
        "n_classes": None, "tolerance": 0.02, "max_partitions": 12, "param": None})
    # Plugin sections: their schema is the plugin's own dataclass, chosen by the config group.
    dataset: Any = None
    strategy: Any = None
    extractor: Any = None
    metrics: Dict[str, Any] = field(default_factory=dict)
