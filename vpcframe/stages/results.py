"""What a round and a whole experiment produce (:func:`vpcframe.pipeline.run_experiment`);
read by the recorder (``vpcframe/tracking/recorder.py``) and by callers."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from vpcframe.plugins.contracts import EvalContext
from vpcframe.stages.labelling import TestGroundTruth
from vpcframe.stages.partition import Partition
from vpcframe.types import Session

if TYPE_CHECKING:  # torch and Lightning: imported by the fit, not by what reads a result
    from vpcframe.stages.finetune import FitResult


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


@dataclass
class ExperimentResult:
    """What one experiment produced.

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
        seed: the run's seed.
        title: the strategy's name (title of the plots).
        started: ``time.perf_counter()`` when the run started (the progress clock's zero).
        parts: the run object (``vpcframe.config.run.RunConfig``: its plugins are recorded
            with the run's model).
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
    parts: Any = None

    @property
    def final(self) -> RoundResult:
        """The last round (the experiment's result)."""
        return self.rounds[-1]

    @property
    def ctx(self) -> EvalContext:
        """The final round's evaluation context (logits, ground truth, class geometry)."""
        return self.final.ctx
