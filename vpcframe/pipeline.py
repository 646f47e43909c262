"""The experiment, in the order of the method: load the sessions → appearance features →
partition → ground truth → fine-tune → evaluate (:func:`run_experiment`), returning an
:class:`~vpcframe.stages.results.ExperimentResult`. Each stage is a function of
:mod:`vpcframe.stages`; partition ... evaluate run once per discovery round
(:func:`run_rounds`, docs/discovery.md).

Everything the run records goes through one :class:`~vpcframe.tracking.recorder.RunRecorder`:
the pipeline tells it what happens as it happens; the caller hands it the finished result
(:meth:`~vpcframe.tracking.recorder.RunRecorder.finished`).
"""

from __future__ import annotations

import logging
import os
import random
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

from vpcframe.config.run import RunConfig
from vpcframe.discovery.diagnostics import round_diagnostics
from vpcframe.plugins.contracts import EvalContext
from vpcframe.stages.labelling import label_test_images, match_test_images
from vpcframe.stages.partition import partition_training
from vpcframe.stages.results import ExperimentResult, RoundResult
from vpcframe.stages.sessions import load_sessions
from vpcframe.tracking import names
from vpcframe.tracking.recorder import RunRecorder, partition_metrics
from vpcframe.tracking.stage_clock import StageClock
from vpcframe.training.late_imports import import_training_libraries
from vpcframe.types import Session, SessionPair

if TYPE_CHECKING:  # torch and Lightning: imported once the sessions are loaded
    from vpcframe.training.job_checkpoints import JobCheckpoints
    from vpcframe.training.module import PlaceClassifier

#: What the rounds import (torch, Lightning and the stages on them), imported once the sessions
#: are loaded (:mod:`vpcframe.training.late_imports`); torch first.
TRAINING_IMPORTS = ("torch", "pytorch_lightning", "vpcframe.features.cache",
                    "vpcframe.discovery.descriptors", "vpcframe.stages.finetune",
                    "vpcframe.stages.evaluate", "vpcframe.training.logger")

log = logging.getLogger(__name__)


def format_metrics(metrics: dict[str, float]) -> str:
    """The metrics table printed at the end of a run (same values as logged to MLflow)."""
    width = max(len(k) for k in metrics)
    lines = [f"  {k:<{width}}  {v:.6g}" for k, v in sorted(metrics.items())]
    return "\n".join(["results:", *lines])


def run_experiment(run: RunConfig, recorder: RunRecorder,
                   checkpoints: JobCheckpoints | None = None) -> ExperimentResult:
    """Run one experiment; return its result (and print its results table).

    Logs the run's progress (``[1/7] load sessions`` ... ``[6/7] evaluate``). ``recorder``
    (its job folder, its MLflow run) receives each record as it happens: the ``data/*`` values
    once the sessions are loaded, each round's partition and scores; the Lightning ``train/``
    and ``val/`` curves go to the recorder's run. ``checkpoints``: the job's resume checkpoints
    (``None``: none are written and the fit starts from scratch).
    """
    _seed_generators(run.seed)
    clock = StageClock()

    clock.start("load sessions")
    sessions = load_sessions(run.dataset, run.extractor.input_size, run.cache_dir)
    train, test = sessions.train, sessions.test
    run.strategy.check_inputs(len(train))
    _torch_ready(run)

    clock.start("appearance features")
    features = _appearance_features(run, train)

    info = _data_info(train, test)
    recorder.sessions_loaded(train, info)
    rounds = run_rounds(run, sessions, features, recorder, checkpoints, on_stage=clock.start)

    final = rounds[-1]
    result = ExperimentResult(
        metrics={**final.metrics, **partition_metrics(final.partition)}, rounds=rounds,
        history=recorder.history, data_info=info, train=train, test=test, features=features,
        job_dir=recorder.job_dir, seed=run.seed, title=run.strategy.config.name,
        started=clock.t0, parts=run)
    print(format_metrics(result.metrics), flush=True)
    return result


def run_rounds(run: RunConfig, sessions: SessionPair, features: np.ndarray | None,
               recorder: RunRecorder, checkpoints: JobCheckpoints | None = None,
               on_stage: Callable[[str, str], None] = lambda stage, note: None,
               ) -> list[RoundResult]:
    """Run ``discovery.rounds`` rounds of partition → ground truth → fine-tune → evaluate;
    return them in order (the last is the result).

    Args:
        features: ``(N, D)`` descriptors for round 1 (``None`` if the strategy needs none);
            round r >= 2 partitions with those of round r-1's checkpoint
            (:mod:`vpcframe.discovery.descriptors`).
        recorder: told of each partition (before training) and of each evaluated round; its
            :meth:`~vpcframe.tracking.recorder.RunRecorder.round_dir` is each round's folder.
        on_stage: called as each stage of a round starts, with the stage's name
            (``partition``, ``ground truth``, ``fine-tune``, ``evaluate``) and a note naming the
            round when there are several (``"round 2/3"``, else ``""``): the run's progress.

    Each round's fine-tuning starts from torch's RNG seeded with ``seed``, so a round's result
    does not depend on what drew random numbers before it (e.g. whether descriptors were
    computed or read from the cache).
    """
    import pytorch_lightning as pl

    from vpcframe.discovery.descriptors import checkpoint_descriptors
    from vpcframe.stages.evaluate import predict_test_logits, score
    from vpcframe.stages.finetune import fine_tune, make_datamodule

    cfg, train, test = run.config, sessions.train, sessions.test
    n_rounds = cfg.discovery.rounds
    match = match_test_images(train.poses, test.poses, cfg.gt)  # independent of the partition
    results: list[RoundResult] = []
    for index in range(1, n_rounds + 1):
        note = f"round {index}/{n_rounds}" if n_rounds > 1 else ""
        on_stage("partition", note)
        record = None
        if index > 1:
            previous = results[-1].fit.checkpoint
            log.info("round %d/%d: descriptors from %s", index, n_rounds, previous)
            features, record = checkpoint_descriptors(
                run.extractor, _require(previous, index - 1), train, run.cache_dir,
                batch_size=cfg.data.feature_batch_size, num_workers=cfg.data.num_workers,
                engine=cfg.trainer.inference_engine)
        partition = partition_training(run.strategy, train.poses, features, run.seed)
        on_stage("ground truth", note)
        truth = label_test_images(match, partition.labels)
        log.info("round %d/%d: %d classes; ground truth: %d valid, %d invalid test images",
                 index, n_rounds, partition.n_classes, truth.n_valid, truth.n_invalid)
        diagnostics = round_diagnostics(train.poses, partition.labels, cfg.gt,
                                        features if n_rounds > 1 else None, run.seed)
        recorder.partitioned(index, partition, truth, record, diagnostics)
        if truth.n_valid == 0:
            raise RuntimeError("no test image has a valid ground truth (check gt.max_distance_m "
                               "and gt.max_heading_deg)")

        on_stage("fine-tune", note)
        pl.seed_everything(run.seed, workers=True, verbose=False)
        datamodule = make_datamodule(train.images, partition.labels, test.images, truth.labels,
                                     cfg.data, run.seed)
        warm = results[-1].fit.checkpoint if index > 1 and cfg.discovery.warm_start else None
        model = initial_classifier(run, partition.n_classes, warm)
        fit = fine_tune(model, datamodule, cfg.trainer, recorder.round_dir(index),
                        _logger(recorder), checkpoints)

        on_stage("evaluate", note)
        logits = predict_test_logits(fit.model, datamodule, cfg.trainer)
        ctx = EvalContext(logits=logits, gt_labels=truth.labels,
                          class_sizes=partition.class_sizes, train_xy=train.poses.xy,
                          train_labels=partition.labels, test_xy=test.poses.xy)
        result = RoundResult(index=index, partition=partition, truth=truth, fit=fit, ctx=ctx,
                             metrics=score(run.metrics, ctx), descriptors=record)
        recorder.evaluated(result)
        results.append(result)
    return results


def initial_classifier(run: RunConfig, n_classes: int,
                       warm_start: Path | None = None) -> PlaceClassifier:
    """A new ``n_classes``-way classifier on the extractor's pretrained backbone, or on the
    backbone saved in checkpoint ``warm_start`` (``discovery.warm_start``); the head is new."""
    from vpcframe.discovery.descriptors import backbone_state
    from vpcframe.stages.finetune import build_classifier

    model = build_classifier(run.extractor, n_classes, run.config.model, run.config.data.augment)
    if warm_start is not None:
        model.backbone.load_state_dict(backbone_state(_require(warm_start, 0)))
        log.info("warm start from the backbone of %s", warm_start)
    return model


def _seed_generators(seed: int) -> None:
    """What ``pytorch_lightning.seed_everything(seed, workers=True)`` does: Python's and NumPy's
    global generators, ``PL_GLOBAL_SEED`` and ``PL_SEED_WORKERS`` (read by Lightning's
    dataloader worker seeding), and torch's generator if torch is imported already (a plugin
    did, or an earlier job of this process); otherwise :func:`_torch_ready` seeds it once torch
    is imported, and nothing can have drawn from it before."""
    os.environ["PL_GLOBAL_SEED"] = str(seed)
    random.seed(seed)
    np.random.seed(seed)
    os.environ["PL_SEED_WORKERS"] = "1"
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.manual_seed(seed)


def _torch_ready(run: RunConfig) -> None:
    """Before the run's first use of torch, once the sessions are loaded: torch and Lightning
    imported (:mod:`vpcframe.training.late_imports`), the accelerator checked, torch's generator
    seeded with the run's seed and its thread count set (``trainer.num_threads``)."""
    import_training_libraries(TRAINING_IMPORTS)
    import torch

    from vpcframe.stages.finetune import apply_num_threads, check_accelerator

    check_accelerator(run.config.trainer)  # trainer=gpu on a machine without one: one line
    torch.manual_seed(run.seed)
    apply_num_threads(run.config.trainer)


def _require(checkpoint: Path | None, index: int) -> Path:
    if checkpoint is None or not Path(checkpoint).exists():
        where = f"round {index} left no checkpoint" if index else f"no checkpoint at {checkpoint}"
        raise RuntimeError(f"{where} to take the backbone from")
    return Path(checkpoint)


def _appearance_features(run: RunConfig, train: Session) -> np.ndarray | None:
    """``(N, D)`` float32 descriptors of ``train`` (from the feature cache) if the strategy
    needs them, else ``None`` (and no network is built)."""
    if not run.strategy.needs_features:
        log.info("strategy %r needs no appearance features: none computed",
                 run.strategy.config.name)
        return None
    from vpcframe.features.cache import compute_descriptors

    return compute_descriptors(run.extractor, train, run.cache_dir,
                               batch_size=run.config.data.feature_batch_size,
                               num_workers=run.config.data.num_workers,
                               engine=run.config.trainer.inference_engine)


def _data_info(train: Session, test: Session) -> dict[str, float]:
    """The ``data/*`` values of :attr:`ExperimentResult.data_info`."""
    prefix = names.DATA_PREFIX
    info = {f"{prefix}{role}_{k}": float(v) for role, s in (("train", train), ("test", test))
            for k, v in s.info.items() if isinstance(v, (int, float))}
    info.update({f"{prefix}train_images": len(train), f"{prefix}test_images": len(test)})
    return info


def _logger(recorder: RunRecorder) -> Any:
    """The Lightning logger writing ``train/``/``val/`` curves into the recorder's run."""
    if recorder.run is None:
        return None
    from vpcframe.training.logger import SharedRunMLFlowLogger

    logger = SharedRunMLFlowLogger(recorder.run.tracking_uri, recorder.run.run_id)
    logger._mlflow_client = recorder.run.client  # reliab-b #27.3: the job's (guarded) client
    return logger


__all__ = ["ExperimentResult", "RoundResult", "format_metrics", "initial_classifier",
           "run_experiment", "run_rounds"]
