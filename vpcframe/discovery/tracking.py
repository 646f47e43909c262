"""What each discovery round logs, into the job folder and the job's MLflow run, while the
rounds run.

:class:`RoundTracker` is a callback (the :class:`~vpcframe.discovery.loop.RoundHooks` of
:func:`vpcframe.pipeline.run_experiment`), not a step after the run: each round's records reach
the run and the folder as soon as the round has them, so a user watching a long run sees round
r's partition and scores before round r+1 trains, and an interrupted run keeps the rounds it
finished. What is written once the rounds are over (``discovery.csv``, ``plots/discovery.png``:
:func:`write_discovery_history`) is :func:`vpcframe.tracking.experiment.record_experiment`'s.

With one round, exactly the single experiment's records: ``partition/*`` and ``test/*`` at
step 0, ``partition.csv`` and ``plots/partition_map.png``. With ``R > 1`` rounds:

- ``partition/*`` and ``test/*`` once per round, as metric history with ``step = round``
  (1..R), so the latest value under each usual name is the final round's;
- ``discovery/ari_prev`` and ``discovery/nmi_prev`` (sklearn's adjusted Rand index and
  normalised mutual information of round r's labels against round r-1's), steps 2..R;
- ``rounds/<r>/partition.csv`` (and ``rounds/<r>/descriptors.json``, where round r's
  features came from) for every round; the final round's partition also under the usual
  ``partition.csv`` and ``plots/partition_map.png``;
- ``discovery.csv`` (one row per round, :attr:`RoundTracker.history`) and
  ``plots/discovery.png`` at the end.

The ``data/*`` values of the sessions go to the run, as tags, before the first round
(:meth:`RoundTracker.sessions_loaded`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from sklearn.metrics import adjusted_rand_score, normalized_mutual_info_score

from vpcframe.discovery.loop import RoundResult
from vpcframe.stages.labelling import TestGroundTruth
from vpcframe.stages.partition import Partition, write_partition_csv
from vpcframe.tracking import names
from vpcframe.tracking.mlflow_run import JobRun
from vpcframe.tracking.sweep_labels import session_tags
from vpcframe.types import Session

DISCOVERY_PREFIX = "discovery/"
HISTORY_ARTIFACT = "discovery.csv"
PLOT_ARTIFACT = "plots/discovery.png"


def partition_agreement(previous: np.ndarray, current: np.ndarray) -> dict[str, float]:
    """``discovery/ari_prev`` and ``discovery/nmi_prev`` between two ``(N,)`` label vectors."""
    return {f"{DISCOVERY_PREFIX}ari_prev": float(adjusted_rand_score(previous, current)),
            f"{DISCOVERY_PREFIX}nmi_prev": float(normalized_mutual_info_score(previous, current))}


def partition_metrics(partition: Partition) -> dict[str, float]:
    return {f"{names.PARTITION_PREFIX}{k}": float(v) for k, v in partition.stats.items()}


class RoundTracker:
    """The :class:`~vpcframe.discovery.loop.RoundHooks` of the pipeline.

    Args:
        rounds: ``discovery.rounds``.
        train: the training session (poses for the partition table and map).
        job_dir: the job's output folder.
        run: the job's MLflow run (``None``: files only).
        plots: draw the partition map.
        title: title of the partition map.

    :attr:`history` holds one row per evaluated round (``round``, ``partition/*``,
    ``discovery/*``, ``test/*``): the rows of ``discovery.csv``.
    """

    def __init__(self, rounds: int, train: Session, job_dir: Path, run: JobRun | None,
                 plots: bool, title: str = "") -> None:
        self.rounds = rounds
        self.train = train
        self.job_dir = Path(job_dir)
        self.run = run
        self.plots = plots
        self.title = title
        self.history: list[dict[str, float]] = []
        self._previous: np.ndarray | None = None
        self._pending: dict[str, float] = {}

    def sessions_loaded(self, info: dict[str, float]) -> None:
        """Tag the run with the ``data/*`` values as soon as the sessions are known (tags, not
        metrics: constants of the data, or cache counters; :func:`session_tags`)."""
        if self.run is not None:
            self.run.set_tags(session_tags(info))

    def _step(self, index: int) -> int:
        return 0 if self.rounds == 1 else index

    def _log(self, metrics: dict[str, float], index: int) -> None:
        if self.run is not None and metrics:
            self.run.log_metrics(metrics, step=self._step(index))

    def _artifact(self, path: Path, artifact_path: str | None) -> None:
        if self.run is not None:
            self.run.log_artifact(path, artifact_path)

    def partitioned(self, index: int, partition: Partition, truth: TestGroundTruth,
                    descriptors: dict[str, Any] | None) -> None:
        metrics = partition_metrics(partition)
        if self._previous is not None:
            metrics.update(partition_agreement(self._previous, partition.labels))
        self._previous = partition.labels
        self._pending = {**metrics, "round": float(index)}
        self._log(metrics, index)
        if self.rounds > 1:
            folder = self.job_dir / "rounds" / str(index)
            csv = write_partition_csv(self.train, partition.labels, folder / names.PARTITION_ARTIFACT)
            self._artifact(csv, f"rounds/{index}")
            if descriptors is not None:
                record = folder / "descriptors.json"
                record.write_text(json.dumps(descriptors, indent=2, sort_keys=True))
                self._artifact(record, f"rounds/{index}")
        if index == self.rounds:  # the final partition under the usual names
            csv = write_partition_csv(self.train, partition.labels,
                                      self.job_dir / names.PARTITION_ARTIFACT)
            self._artifact(csv, None)
            if self.plots:
                from vpcframe.plots.partition_map import plot_partition_map

                png = plot_partition_map(self.train.poses, partition.labels,
                                         self.job_dir / names.PARTITION_MAP_ARTIFACT,
                                         title=self.title)
                self._artifact(png, "plots")

    def evaluated(self, result: RoundResult) -> None:
        self._log(result.metrics, result.index)
        self.history.append({**self._pending, **result.metrics})


def write_discovery_history(history: list[dict[str, float]], job_dir: Path, run: JobRun | None,
                            plots: bool, title: str = "") -> list[Path]:
    """Write (and log to ``run``) ``discovery.csv``, one row per round of ``history``
    (:attr:`RoundTracker.history`), and with ``plots`` ``plots/discovery.png``. Returns the
    paths written."""
    table = pd.DataFrame(history)
    csv = Path(job_dir) / HISTORY_ARTIFACT
    table.to_csv(csv, index=False)
    if run is not None:
        run.log_artifact(csv, None)
    paths = [csv]
    if plots:
        from vpcframe.plots.discovery import plot_discovery

        png = plot_discovery(table, Path(job_dir) / PLOT_ARTIFACT, title=title)
        if run is not None:
            run.log_artifact(png, "plots")
        paths.append(png)
    return paths
