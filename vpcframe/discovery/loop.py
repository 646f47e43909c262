"""The discovery loop: partition → labelled data → fine-tune → evaluate, ``rounds`` times.

:func:`run_rounds` is the experiment's middle for any ``discovery.rounds`` (1 is the plain
experiment). Round 1 partitions with the descriptors it is given (the extractor's, or ``None``
for a strategy without features); round r >= 2 with those of round r-1's checkpoint
(:mod:`vpcframe.discovery.descriptors`). Every round is evaluated; what is logged is left to
the :class:`RoundHooks` the caller passes.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Protocol

import numpy as np
import pytorch_lightning as pl

from vpcframe.config.schema import DataConfig, DiscoveryConfig, ModelConfig, TrainerConfig
from vpcframe.discovery.descriptors import backbone_state, checkpoint_descriptors
from vpcframe.plugins.contracts import EvalContext, Extractor, Metric, Strategy
from vpcframe.stages.evaluate import predict_test_logits, score
from vpcframe.stages.finetune import FitResult, build_classifier, fine_tune, make_datamodule
from vpcframe.stages.labelling import TestGroundTruth, label_test_images
from vpcframe.stages.partition import Partition, partition_training
from vpcframe.training.module import PlaceClassifier
from vpcframe.types import Session

log = logging.getLogger(__name__)


@dataclass
class RoundInputs:
    """What every round shares. ``match``: ``(M,)`` training-image index of each test image or
    -1 (:func:`vpcframe.stages.labelling.match_test_images`, independent of the partition)."""

    strategy: Strategy
    extractor: Extractor
    metrics: dict[str, Metric]
    train: Session
    test: Session
    match: np.ndarray
    data: DataConfig
    model: ModelConfig
    trainer: TrainerConfig
    discovery: DiscoveryConfig
    seed: int
    cache_dir: Path
    job_dir: Path


@dataclass
class RoundResult:
    """One round. ``metrics``: the metric plugins' ``test/<key>`` values; ``descriptors``:
    where the partition's features came from (``None`` for round 1)."""

    index: int
    partition: Partition
    truth: TestGroundTruth
    fit: FitResult
    ctx: EvalContext
    metrics: dict[str, float]
    descriptors: dict[str, Any] | None = None


class RoundHooks(Protocol):
    """Called by :func:`run_rounds` as each round goes (e.g. to log to MLflow)."""

    def partitioned(self, index: int, partition: Partition, truth: TestGroundTruth,
                    descriptors: dict[str, Any] | None) -> None: ...

    def evaluated(self, result: RoundResult) -> None: ...


def round_dir(inputs: RoundInputs, index: int) -> Path:
    """Output folder of round ``index``: the job folder itself for a single round, else
    ``<job>/rounds/<index>`` (checkpoints, partition, descriptors record)."""
    if inputs.discovery.rounds == 1:
        return inputs.job_dir
    return inputs.job_dir / "rounds" / str(index)


def initial_classifier(inputs: RoundInputs, n_classes: int,
                       warm_start: Path | None = None) -> PlaceClassifier:
    """A new ``n_classes``-way classifier on the extractor's pretrained backbone, or on the
    backbone saved in checkpoint ``warm_start`` (``discovery.warm_start``); the head is new."""
    model = build_classifier(inputs.extractor, n_classes, inputs.model, inputs.data.augment)
    if warm_start is not None:
        model.backbone.load_state_dict(backbone_state(_require(warm_start, 0)))
        log.info("warm start from the backbone of %s", warm_start)
    return model


def run_rounds(inputs: RoundInputs, features: np.ndarray | None, hooks: RoundHooks,
               make_logger: Callable[[int], Any] = lambda index: None,
               on_stage: Callable[[str, str], None] = lambda stage, note: None,
               ) -> list[RoundResult]:
    """Run ``inputs.discovery.rounds`` rounds; return them in order (the last is the result).

    Args:
        features: ``(N, D)`` descriptors for round 1 (``None`` if the strategy needs none).
        hooks: told of each partition (before training) and of each evaluated round.
        make_logger: the Lightning logger of round ``index`` (or ``None``).
        on_stage: called as each stage of a round starts, with the stage's name
            (``partition``, ``ground truth``, ``fine-tune``, ``evaluate``) and a note naming the
            round when there are several (``"round 2/3"``, else ``""``): the run's progress.

    Each round's fine-tuning starts from torch's RNG seeded with ``inputs.seed``, so a round's
    result does not depend on what drew random numbers before it (e.g. whether descriptors
    were computed or read from the cache).
    """
    cfg = inputs.discovery
    results: list[RoundResult] = []
    for index in range(1, cfg.rounds + 1):
        out_dir = round_dir(inputs, index)
        note = f"round {index}/{cfg.rounds}" if cfg.rounds > 1 else ""
        on_stage("partition", note)
        record = None
        if index > 1:
            previous = results[-1].fit.checkpoint
            log.info("round %d/%d: descriptors from %s", index, cfg.rounds, previous)
            features, record = checkpoint_descriptors(
                inputs.extractor, _require(previous, index - 1), inputs.train, inputs.cache_dir,
                batch_size=inputs.data.feature_batch_size, num_workers=inputs.data.num_workers)
        partition = partition_training(inputs.strategy, inputs.train.poses, features, inputs.seed)
        on_stage("ground truth", note)
        truth = label_test_images(inputs.match, partition.labels)
        log.info("round %d/%d: %d classes; ground truth: %d valid, %d invalid test images",
                 index, cfg.rounds, partition.n_classes, truth.n_valid, truth.n_invalid)
        hooks.partitioned(index, partition, truth, record)
        if truth.n_valid == 0:
            raise RuntimeError("no test image has a valid ground truth (check gt.max_distance_m "
                               "and gt.max_heading_deg)")

        on_stage("fine-tune", note)

        pl.seed_everything(inputs.seed, workers=True, verbose=False)
        datamodule = make_datamodule(inputs.train.images, partition.labels, inputs.test.images,
                                     truth.labels, inputs.data, inputs.seed)
        warm = results[-1].fit.checkpoint if index > 1 and cfg.warm_start else None
        model = initial_classifier(inputs, partition.n_classes, warm)
        fit = fine_tune(model, datamodule, inputs.trainer, out_dir, make_logger(index))

        on_stage("evaluate", note)
        logits = predict_test_logits(fit.model, datamodule, inputs.trainer)
        ctx = EvalContext(logits=logits, gt_labels=truth.labels,
                          class_sizes=partition.class_sizes, train_xy=inputs.train.poses.xy,
                          train_labels=partition.labels, test_xy=inputs.test.poses.xy)
        result = RoundResult(index=index, partition=partition, truth=truth, fit=fit, ctx=ctx,
                             metrics=score(inputs.metrics, ctx), descriptors=record)
        hooks.evaluated(result)
        results.append(result)
    return results


def _require(checkpoint: Path | None, index: int) -> Path:
    if checkpoint is None or not Path(checkpoint).exists():
        where = f"round {index} left no checkpoint" if index else f"no checkpoint at {checkpoint}"
        raise RuntimeError(f"{where} to take the backbone from")
    return Path(checkpoint)
