"""Typed schemas of the non-plugin config sections. They are stored in Hydra's ConfigStore as
``vpcframe_schema`` (the base of ``conf/config.yaml``), so a mistyped key or a wrong type fails
when the config is composed, before anything runs."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional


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
    #: ``-`` in front to negate it, e.g. ``-test/loc_median_m``.
    objective: str = "test/sr_top5"
    #: At the end of a multirun, make ``vpcframe-report``'s table of the sweep's runs and log it
    #: to the sweep's parent run under ``report/`` (files also in ``<sweep dir>/report``).
    report_at_end: bool = False
    #: ``--group-by`` keys of that report (mean ± std over the other runs, e.g. the seeds).
    report_group_by: List[str] = field(default_factory=lambda: ["strategy"])


@dataclass
class GroundTruthConfig:
    """Ground truth of a test image (docs/METHOD.md, section 3): heading within
    ``max_heading_deg`` degrees, then the nearest training image, valid if within
    ``max_distance_m`` metres."""

    max_heading_deg: float = 20.0
    max_distance_m: float = 18.0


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


@dataclass
class TrainerConfig:
    """Arguments of ``pytorch_lightning.Trainer`` (the ``trainer`` config group sets presets)."""

    accelerator: str = "cpu"
    devices: Any = 1
    strategy: str = "auto"
    precision: str = "32-true"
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
    # Plugin sections: their schema is the plugin's own dataclass, chosen by the config group.
    dataset: Any = None
    strategy: Any = None
    extractor: Any = None
    metrics: Dict[str, Any] = field(default_factory=dict)
