"""The experiment, in the order of the method: load the sessions → appearance features →
partition → ground truth → fine-tune → evaluate (:func:`run_experiment`), returning an
:class:`ExperimentResult`. Each stage is a function of :mod:`vpcframe.stages` (partition ...
evaluate run once per discovery round, :func:`vpcframe.discovery.run_rounds`).

What the finished experiment leaves in its job folder and its MLflow run (``metrics.json``,
``per_class.csv``, plots) is written afterwards from that result, by
:func:`vpcframe.tracking.experiment.record_experiment`; what reaches the run while it goes
is listed in :func:`run_experiment`."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytorch_lightning as pl
from omegaconf import DictConfig, OmegaConf

from vpcframe.config.schema import (
    DataConfig,
    DiscoveryConfig,
    GroundTruthConfig,
    ModelConfig,
    PathsConfig,
    PlotsConfig,
    TrainerConfig,
)
from vpcframe.discovery import RoundInputs, RoundResult, run_rounds, validate_discovery_config
from vpcframe.discovery.tracking import RoundTracker, partition_metrics
from vpcframe.plugins.contracts import Dataset, EvalContext, Extractor, Metric, Strategy
from vpcframe.plugins.registry import PluginRegistry, get_registry
from vpcframe.stages.finetune import apply_num_threads
from vpcframe.stages.labelling import match_test_images
from vpcframe.stages.sessions import load_sessions
from vpcframe.strategies.class_target import ClassTargetConfig, with_class_target
from vpcframe.tracking.mlflow_run import JobRun
from vpcframe.tracking.progress import StageClock
from vpcframe.types import Session
from vpcframe.validation import check_seed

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
    #: The run's ``seed``: Lightning (and its workers), the partition, the plots' samples.
    seed: int
    #: ``paths.*`` (resolved): ``paths.cache`` holds the worlds, images and features.
    paths: PathsConfig
    #: ``plots.*``: whether the run draws its plots, and the gallery's size.
    plots: PlotsConfig


def _section(cfg: DictConfig, key: str, cls: type) -> Any:
    """``cfg.<key>`` as a ``cls`` instance: ``to_object`` calls the constructor with the merged
    values, so the dataclass's ``__post_init__`` checks the final config (ValueError naming the
    key). The node is resolved first: its interpolations may point outside it (``paths.cache``
    is ``${paths.outputs}/cache``)."""
    node = cfg.get(key)
    values = OmegaConf.to_container(node, resolve=True) if node is not None else {}
    return OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(cls), values))


def build_parts(cfg: DictConfig, registry: PluginRegistry | None = None) -> ExperimentParts:
    """Construct every plugin and config section from ``cfg``; each config dataclass validates
    itself on construction. Raises ``ValueError`` naming the bad key, or a plugin error, before
    any work."""
    registry = registry or get_registry()
    if not cfg.metrics:
        raise ValueError("metrics: select at least one metric plugin, e.g. metrics=[sr,loss]")
    parts = ExperimentParts(
        dataset=registry.create("dataset", cfg.dataset),
        # class_target.n_classes set: the strategy's K (or M, img_max) is searched (#26).
        strategy=with_class_target(registry.create("strategy", cfg.strategy),
                                   _section(cfg, "class_target", ClassTargetConfig)),
        extractor=registry.create("extractor", cfg.extractor),
        metrics={key: registry.create("metric", node) for key, node in cfg.metrics.items()},
        gt=_section(cfg, "gt", GroundTruthConfig),
        data=_section(cfg, "data", DataConfig),
        model=_section(cfg, "model", ModelConfig),
        trainer=_section(cfg, "trainer", TrainerConfig),
        discovery=_section(cfg, "discovery", DiscoveryConfig),
        seed=check_seed("seed", cfg.seed),  # reliab-b #27.13: numpy's range, before the run
        paths=_section(cfg, "paths", PathsConfig),
        plots=_section(cfg, "plots", PlotsConfig),
    )
    validate_discovery_config(parts.discovery, parts.strategy)
    parts.extractor.ensure_weights()  # a missing weights file fails here, not mid-run
    return parts


@dataclass
class ExperimentResult:
    """What one experiment produced (:func:`run_experiment`).

    Attributes:
        metrics: the final round's ``test/<key>`` (metric plugins) and ``partition/<key>``
            values: the printed results table, ``metrics.json``, the sweeper's objective.
        rounds: every round, in order (one for ``discovery.rounds=1``); the last is the result.
        history: one row per round (``round``, ``partition/*``, ``discovery/*``, ``test/*``),
            the rows of ``discovery.csv``.
        data_info: the ``data/*`` values: ``data/train_images``, ``data/test_images`` and each
            session's numeric ``info`` as ``data/<role>_<key>``.
        train: the training session (``N`` images); test: the test session (``M`` images).
        features: ``(N, D)`` float32 appearance descriptors round 1 partitioned with, or
            ``None`` for a strategy that needs none.
        job_dir: the job's output folder.
        seed: the run's seed (``ExperimentParts.seed``).
        title: the strategy's name (title of the plots).
        started: ``time.perf_counter()`` when the run started (the progress clock's zero).
        parts: the run's parts (the model logged with the run records its plugins).
    """

    metrics: dict[str, float]
    rounds: list[RoundResult]
    history: list[dict[str, float]]
    data_info: dict[str, float]
    train: Session
    test: Session
    features: np.ndarray | None
    job_dir: Path
    seed: int
    title: str
    started: float
    parts: ExperimentParts | None = None

    @property
    def final(self) -> RoundResult:
        """The last round (the experiment's result)."""
        return self.rounds[-1]

    @property
    def ctx(self) -> EvalContext:
        """The final round's evaluation context (logits, ground truth, class geometry)."""
        return self.final.ctx


def format_metrics(metrics: dict[str, float]) -> str:
    """The metrics table printed at the end of a run (same values as logged to MLflow)."""
    width = max(len(k) for k in metrics)
    lines = [f"  {k:<{width}}  {v:.6g}" for k, v in sorted(metrics.items())]
    return "\n".join(["results:", *lines])


def run_experiment(parts: ExperimentParts, job_dir: Path,
                   run: JobRun | None = None) -> ExperimentResult:
    """Run one experiment; return its :class:`ExperimentResult` (and print its results table).

    Logs the run's progress (``[1/7] load sessions`` ... ``[6/7] evaluate``). Writes into
    ``job_dir`` what the stages leave as they go: the checkpoints, ``partition.csv`` (and
    ``rounds/<r>/``), the partition map with ``parts.plots.enabled``. With ``run``, the records
    that belong to the time they happen reach it as they happen, through callbacks: the
    ``data/*`` values once the sessions are loaded, each round's ``partition/*`` and
    ``test/*`` values and partition (:class:`vpcframe.discovery.tracking.RoundTracker`), the
    Lightning ``train/`` and ``val/`` curves. Nothing else is logged: the records of the
    finished run are :func:`vpcframe.tracking.experiment.record_experiment`'s.
    """
    job_dir = Path(job_dir)
    cache_dir = Path(parts.paths.cache).expanduser().resolve()
    pl.seed_everything(parts.seed, workers=True, verbose=False)
    apply_num_threads(parts.trainer)
    clock = StageClock()

    clock.start("load sessions")
    sessions = load_sessions(parts.dataset, parts.extractor.input_size, cache_dir)
    train, test = sessions.train, sessions.test
    parts.strategy.check_inputs(len(train))

    clock.start("appearance features")
    features = _appearance_features(parts, train, cache_dir)

    title = parts.strategy.config.name
    tracker = RoundTracker(parts.discovery.rounds, train, job_dir, run, parts.plots.enabled,
                           title=title)
    info = _data_info(train, test)
    tracker.sessions_loaded(info)
    inputs = RoundInputs(
        strategy=parts.strategy, extractor=parts.extractor, metrics=parts.metrics, train=train,
        test=test, match=match_test_images(train.poses, test.poses, parts.gt), data=parts.data,
        model=parts.model, trainer=parts.trainer, discovery=parts.discovery, seed=parts.seed,
        cache_dir=cache_dir, job_dir=job_dir)
    rounds = run_rounds(inputs, features, tracker, make_logger=lambda index: _logger(run),
                        on_stage=clock.start)  # partition ... evaluate, once per round

    final = rounds[-1]
    result = ExperimentResult(
        metrics={**final.metrics, **partition_metrics(final.partition)}, rounds=rounds,
        history=tracker.history, data_info=info, train=train, test=test, features=features,
        job_dir=job_dir, seed=parts.seed, title=title, started=clock.t0, parts=parts)
    print(format_metrics(result.metrics), flush=True)
    return result


def _appearance_features(parts: ExperimentParts, train: Session,
                         cache_dir: Path) -> np.ndarray | None:
    """``(N, D)`` float32 descriptors of ``train`` (from the feature cache) if the strategy
    needs them, else ``None`` (and no network is built)."""
    if not parts.strategy.needs_features:
        log.info("strategy %r needs no appearance features: none computed",
                 parts.strategy.config.name)
        return None
    from vpcframe.features.cache import compute_descriptors

    return compute_descriptors(parts.extractor, train, cache_dir,
                               batch_size=parts.data.feature_batch_size,
                               num_workers=parts.data.num_workers)


def _data_info(train: Session, test: Session) -> dict[str, float]:
    """The ``data/*`` values of :attr:`ExperimentResult.data_info`."""
    info = {f"data/{role}_{k}": float(v) for role, s in (("train", train), ("test", test))
            for k, v in s.info.items() if isinstance(v, (int, float))}
    info.update({"data/train_images": len(train), "data/test_images": len(test)})
    return info


def _logger(run: JobRun | None):
    """The Lightning logger writing ``train/``/``val/`` curves into the job's run."""
    if run is None:
        return None
    from vpcframe.training.logger import SharedRunMLFlowLogger

    logger = SharedRunMLFlowLogger(run.tracking_uri, run.run_id)
    logger._mlflow_client = run.client  # reliab-b #27.3: the job's (guarded) client
    return logger


__all__ = ["ExperimentParts", "ExperimentResult", "build_parts", "run_experiment", "format_metrics"]
