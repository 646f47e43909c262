"""The experiment: load sessions → features → partition → labelled data → fine-tune → evaluate
→ log. Each stage is a plain function in :mod:`vpcframe.stages`; this module wires them, writes
the job's output folder and mirrors everything into the job's MLflow run."""

from __future__ import annotations

import json
import logging
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytorch_lightning as pl
from omegaconf import DictConfig, OmegaConf

from vpcframe.config.schema import DataConfig, GroundTruthConfig, ModelConfig, TrainerConfig
from vpcframe.plugins.contracts import Dataset, EvalContext, Extractor, Metric, Strategy
from vpcframe.plugins.registry import PluginRegistry, get_registry
from vpcframe.stages.evaluate import predict_test_logits, score
from vpcframe.stages.features import appearance_features
from vpcframe.stages.finetune import (
    apply_num_threads,
    build_classifier,
    fine_tune,
    make_datamodule,
    validate_trainer_config,
)
from vpcframe.stages.labelling import label_test_images, match_test_images, validate_gt_config
from vpcframe.stages.partition import partition_training, write_partition_csv
from vpcframe.stages.sessions import load_sessions
from vpcframe.tracking import names
from vpcframe.tracking.mlflow_run import JobRun
from vpcframe.training.data import validate_data_config
from vpcframe.training.module import validate_model_config

log = logging.getLogger(__name__)


@dataclass
class ExperimentParts:
    """The validated pieces of one run, built before anything expensive happens."""

    dataset: Dataset
    strategy: Strategy
    extractor: Extractor
    metrics: dict[str, Metric]
    gt: GroundTruthConfig
    data: DataConfig
    model: ModelConfig
    trainer: TrainerConfig


def _section(cfg: DictConfig, key: str, cls: type) -> Any:
    return OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(cls), cfg[key]))


def build_parts(cfg: DictConfig, registry: PluginRegistry | None = None) -> ExperimentParts:
    """Construct every plugin from ``cfg`` (validating its parameters) and check the other
    sections. Raises ``ValueError`` naming the bad key, or a plugin error, before any work."""
    registry = registry or get_registry()
    if not cfg.metrics:
        raise ValueError("metrics: select at least one metric plugin, e.g. metrics=[sr,loss]")
    parts = ExperimentParts(
        dataset=registry.create("dataset", cfg.dataset),
        strategy=registry.create("strategy", cfg.strategy),
        extractor=registry.create("extractor", cfg.extractor),
        metrics={key: registry.create("metric", node) for key, node in cfg.metrics.items()},
        gt=_section(cfg, "gt", GroundTruthConfig),
        data=_section(cfg, "data", DataConfig),
        model=_section(cfg, "model", ModelConfig),
        trainer=_section(cfg, "trainer", TrainerConfig),
    )
    validate_gt_config(parts.gt)
    validate_data_config(parts.data)
    validate_model_config(parts.model)
    validate_trainer_config(parts.trainer)
    parts.extractor.ensure_weights()  # a missing weights file fails here, not mid-run
    return parts


class _StageClock:
    """Logs ``[i/n] stage`` lines with elapsed seconds (progress of the whole run)."""

    STAGES = ("load sessions", "appearance features", "partition", "ground truth",
              "fine-tune", "evaluate", "plots and artifacts")

    def __init__(self) -> None:
        self.t0 = time.perf_counter()

    def start(self, stage: str) -> None:
        i = self.STAGES.index(stage) + 1
        log.info("[%d/%d] %s (t=%.0fs)", i, len(self.STAGES), stage, time.perf_counter() - self.t0)


def format_metrics(metrics: dict[str, float]) -> str:
    """The metrics table printed at the end of a run (same values as logged to MLflow)."""
    width = max(len(k) for k in metrics)
    lines = [f"  {k:<{width}}  {v:.6g}" for k, v in sorted(metrics.items())]
    return "\n".join(["results:", *lines])


def run_experiment(cfg: DictConfig, parts: ExperimentParts, job_dir: Path,
                   run: JobRun | None = None) -> dict[str, float]:
    """Run one experiment; return every logged metric (``test/...`` and ``partition/...``)."""
    job_dir = Path(job_dir)
    cache_dir = Path(cfg.paths.cache).expanduser().resolve()
    seed = int(cfg.seed)
    pl.seed_everything(seed, workers=True, verbose=False)
    apply_num_threads(parts.trainer)
    clock = _StageClock()

    clock.start("load sessions")
    sessions = load_sessions(parts.dataset, parts.extractor.input_size, cache_dir)
    train, test = sessions.train, sessions.test
    parts.strategy.check_inputs(len(train))
    info = {f"data/{role}_{k}": float(v) for role, s in (("train", train), ("test", test))
            for k, v in s.info.items() if isinstance(v, (int, float))}
    info.update({"data/train_images": len(train), "data/test_images": len(test)})

    clock.start("appearance features")
    features = appearance_features(parts.strategy, parts.extractor, train, cache_dir,
                                   batch_size=parts.data.feature_batch_size,
                                   num_workers=parts.data.num_workers)
    if features is None:
        log.info("strategy %r needs no appearance features: none computed",
                 parts.strategy.config.name)

    clock.start("partition")
    partition = partition_training(parts.strategy, train.poses, features, seed)
    partition_metrics = {f"{names.PARTITION_PREFIX}{k}": float(v) for k, v in partition.stats.items()}
    log.info("partition: %d classes, sizes min/median/max %g/%g/%g", partition.n_classes,
             partition.stats["size_min"], partition.stats["size_median"], partition.stats["size_max"])
    partition_csv = write_partition_csv(train, partition.labels, job_dir / names.PARTITION_ARTIFACT)
    artifacts: list[tuple[Path, str | None]] = [(partition_csv, None)]
    if cfg.plots.enabled:
        from vpcframe.plots.partition_map import plot_partition_map

        title = parts.strategy.config.name
        map_png = plot_partition_map(train.poses, partition.labels,
                                     job_dir / names.PARTITION_MAP_ARTIFACT, title=title)
        artifacts.append((map_png, "plots"))
    if run is not None:
        run.log_metrics({**partition_metrics, **info})
        for path, artifact_path in artifacts:
            run.log_artifact(path, artifact_path)

    clock.start("ground truth")
    match = match_test_images(train.poses, test.poses, parts.gt)
    truth = label_test_images(match, partition.labels)
    log.info("ground truth: %d valid, %d invalid test images", truth.n_valid, truth.n_invalid)
    if truth.n_valid == 0:
        raise RuntimeError("no test image has a valid ground truth (gt.max_distance_m="
                           f"{parts.gt.max_distance_m}, gt.max_heading_deg={parts.gt.max_heading_deg})")

    clock.start("fine-tune")
    datamodule = make_datamodule(train.images, partition.labels, test.images, truth.labels,
                                 parts.data, seed)
    model = build_classifier(parts.extractor, partition.n_classes, parts.model, parts.data.augment)
    logger = None
    if run is not None:
        from vpcframe.training.logger import SharedRunMLFlowLogger

        logger = SharedRunMLFlowLogger(run.tracking_uri, run.run_id)
    fit = fine_tune(model, datamodule, parts.trainer, job_dir, logger)

    clock.start("evaluate")
    logits = predict_test_logits(fit.model, datamodule, parts.trainer)
    ctx = EvalContext(logits=logits, gt_labels=truth.labels, class_sizes=partition.class_sizes,
                      train_xy=train.poses.xy, train_labels=partition.labels,
                      test_xy=test.poses.xy)
    test_metrics = score(parts.metrics, ctx)
    all_metrics = {**test_metrics, **partition_metrics}
    print(format_metrics(all_metrics), flush=True)

    clock.start("plots and artifacts")
    (job_dir / "metrics.json").write_text(json.dumps(all_metrics, indent=2, sort_keys=True))
    from vpcframe.metrics.per_class import per_class_table

    per_class_csv = job_dir / names.PER_CLASS_ARTIFACT
    per_class_table(ctx).to_csv(per_class_csv, index=False)
    artifacts = [(job_dir / "metrics.json", None), (per_class_csv, None)]
    if cfg.plots.enabled:
        from vpcframe.plots.evaluation import write_evaluation_plots

        for png in write_evaluation_plots(job_dir / "plots", ctx, train, test, seed=seed,
                                          gallery_classes=cfg.plots.gallery_classes):
            artifacts.append((Path(png), "plots"))
    if run is not None:
        run.log_metrics(test_metrics)
        for path, artifact_path in artifacts:
            run.log_artifact(path, artifact_path)
    log.info("done in %.0fs; outputs in %s", time.perf_counter() - clock.t0, job_dir)
    return all_metrics


__all__ = ["ExperimentParts", "build_parts", "run_experiment", "format_metrics"]
