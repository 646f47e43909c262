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

from vpcframe.config.schema import (
    DataConfig,
    DiscoveryConfig,
    GroundTruthConfig,
    ModelConfig,
    TrainerConfig,
)
from vpcframe.discovery import RoundInputs, run_rounds, validate_discovery_config
from vpcframe.discovery.tracking import RoundTracker, partition_metrics
from vpcframe.plugins.contracts import Dataset, Extractor, Metric, Strategy
from vpcframe.plugins.registry import PluginRegistry, get_registry
from vpcframe.stages.features import appearance_features
from vpcframe.stages.finetune import apply_num_threads
from vpcframe.stages.labelling import match_test_images
from vpcframe.stages.sessions import load_sessions
from vpcframe.tracking import names
from vpcframe.tracking.mlflow_run import JobRun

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
    discovery: DiscoveryConfig


def _section(cfg: DictConfig, key: str, cls: type) -> Any:
    """``cfg.<key>`` as a ``cls`` instance: ``to_object`` calls the constructor with the merged
    values, so the dataclass's ``__post_init__`` checks the final config (ValueError naming the
    key)."""
    node = cfg.get(key)
    return OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(cls), node or {}))


def build_parts(cfg: DictConfig, registry: PluginRegistry | None = None) -> ExperimentParts:
    """Construct every plugin and config section from ``cfg``; each config dataclass validates
    itself on construction. Raises ``ValueError`` naming the bad key, or a plugin error, before
    any work."""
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
        discovery=_section(cfg, "discovery", DiscoveryConfig),
    )
    validate_discovery_config(parts.discovery, parts.strategy)
    parts.extractor.ensure_weights()  # a missing weights file fails here, not mid-run
    return parts


class _StageClock:
    """Logs ``[i/n] stage`` lines with elapsed seconds (progress of the whole run)."""

    STAGES = ("load sessions", "appearance features", "partition", "ground truth",
              "fine-tune", "evaluate", "plots and artifacts")

    def __init__(self) -> None:
        self.t0 = time.perf_counter()

    def start(self, stage: str, note: str = "") -> None:
        i = self.STAGES.index(stage) + 1
        log.info("[%d/%d] %s%s (t=%.0fs)", i, len(self.STAGES), stage, f", {note}" if note else "",
                 time.perf_counter() - self.t0)


def format_metrics(metrics: dict[str, float]) -> str:
    """The metrics table printed at the end of a run (same values as logged to MLflow)."""
    width = max(len(k) for k in metrics)
    lines = [f"  {k:<{width}}  {v:.6g}" for k, v in sorted(metrics.items())]
    return "\n".join(["results:", *lines])


def _logger(run: JobRun | None):
    """The Lightning logger writing ``train/``/``val/`` curves into the job's run."""
    if run is None:
        return None
    from vpcframe.training.logger import SharedRunMLFlowLogger

    return SharedRunMLFlowLogger(run.tracking_uri, run.run_id)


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

    if run is not None:
        run.log_metrics(info)
    inputs = RoundInputs(
        strategy=parts.strategy, extractor=parts.extractor, metrics=parts.metrics, train=train,
        test=test, match=match_test_images(train.poses, test.poses, parts.gt), data=parts.data,
        model=parts.model, trainer=parts.trainer, discovery=parts.discovery, seed=seed,
        cache_dir=cache_dir, job_dir=job_dir)
    tracker = RoundTracker(parts.discovery.rounds, train, job_dir, run, bool(cfg.plots.enabled),
                           title=parts.strategy.config.name)
    results = run_rounds(inputs, features, tracker, make_logger=lambda index: _logger(run),
                         on_stage=clock.start)  # partition ... evaluate, once per round
    final = results[-1]
    ctx, test_metrics = final.ctx, final.metrics
    all_metrics = {**test_metrics, **partition_metrics(final.partition)}
    print(format_metrics(all_metrics), flush=True)

    clock.start("plots and artifacts")
    (job_dir / "metrics.json").write_text(json.dumps(all_metrics, indent=2, sort_keys=True))
    from vpcframe.metrics.per_class import per_class_table

    per_class_csv = job_dir / names.PER_CLASS_ARTIFACT
    per_class_table(ctx).to_csv(per_class_csv, index=False)
    artifacts = [(job_dir / "metrics.json", None), (per_class_csv, None)]
    tracker.finish()
    if cfg.plots.enabled:
        from vpcframe.plots.evaluation import write_evaluation_plots

        for png in write_evaluation_plots(job_dir / "plots", ctx, train, test, seed=seed,
                                          gallery_classes=cfg.plots.gallery_classes):
            artifacts.append((Path(png), "plots"))
    if run is not None:
        for path, artifact_path in artifacts:
            run.log_artifact(path, artifact_path)
    log.info("done in %.0fs; outputs in %s", time.perf_counter() - clock.t0, job_dir)
    return all_metrics


__all__ = ["ExperimentParts", "build_parts", "run_experiment", "format_metrics"]
