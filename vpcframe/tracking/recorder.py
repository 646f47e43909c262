"""Everything a run records, into its job folder and its MLflow run: :class:`RunRecorder`.

The pipeline tells the recorder what happens as it happens (so a user watching a long run sees
round r's partition and scores before round r+1 trains, and an interrupted run keeps the rounds
it finished); the caller hands it the finished result (:meth:`RunRecorder.finished`). What is
recorded, per round and at the end, is listed in docs/discovery.md ("What is recorded"); the
names and paths are those of ``vpcframe/tracking/names.py``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from vpcframe.config.run import RunConfig
from vpcframe.config.schema import PlotsConfig
from vpcframe.stages.labelling import TestGroundTruth
from vpcframe.stages.partition import Partition, write_partition_csv
from vpcframe.stages.results import ExperimentResult, RoundResult
from vpcframe.tracking import names
from vpcframe.tracking.mlflow_run import JobRun
from vpcframe.tracking.stage_clock import StageClock
from vpcframe.tracking.sweep_labels import session_tags
from vpcframe.types import Session


def partition_agreement(previous: np.ndarray, current: np.ndarray) -> dict[str, float]:
    """``discovery/ari_prev`` and ``discovery/nmi_prev`` between two ``(N,)`` label vectors."""
    from sklearn.metrics import adjusted_rand_score, normalized_mutual_info_score

    prefix = names.DISCOVERY_PREFIX
    return {f"{prefix}ari_prev": float(adjusted_rand_score(previous, current)),
            f"{prefix}nmi_prev": float(normalized_mutual_info_score(previous, current))}


def partition_metrics(partition: Partition) -> dict[str, float]:
    """The ``partition/*`` values of a partition (class count and sizes)."""
    return {f"{names.PARTITION_PREFIX}{k}": float(v) for k, v in partition.stats.items()}


class RunRecorder:
    """Writes a run's records into ``job_dir`` and logs them to ``run`` (``None``: files only).

    Args:
        job_dir: the job's output folder.
        run: the job's MLflow run.
        plots: the ``plots`` section (draw the plots; the gallery's size).
        rounds: ``discovery.rounds``.
        title: title of the plots (the strategy's name).
        tracking: the ``tracking`` section (``log_model``, ``register_model``); ``None``: no
            model is saved (predictions and the failure gallery still are).

    :attr:`history` holds one row per evaluated round (``round``, ``partition/*``,
    ``discovery/*``, ``test/*``): the rows of ``discovery.csv``.
    """

    def __init__(self, job_dir: Path, run: JobRun | None, plots: PlotsConfig, rounds: int,
                 title: str = "", tracking: Any = None) -> None:
        self.job_dir = Path(job_dir)
        self.tracking = tracking
        self.run = run
        self.plots = plots
        self.rounds = rounds
        self.title = title
        self.history: list[dict[str, float]] = []
        self._train: Session | None = None
        self._previous: np.ndarray | None = None
        self._pending: dict[str, float] = {}

    @classmethod
    def of(cls, run: RunConfig, job_dir: Path, mlflow_run: JobRun | None = None) -> RunRecorder:
        """The recorder of run object ``run`` (its plots, rounds and strategy's name)."""
        return cls(job_dir, mlflow_run, run.config.plots, run.config.discovery.rounds,
                   title=run.strategy.config.name, tracking=run.config.tracking)

    def round_dir(self, index: int) -> Path:
        """Output folder of round ``index`` (:func:`vpcframe.tracking.names.round_folder`):
        its checkpoints and, with several rounds, its partition and descriptors record."""
        return self.job_dir / names.round_folder(index, self.rounds)

    def _log(self, metrics: dict[str, float], index: int) -> None:
        if self.run is not None and metrics:
            self.run.log_metrics(metrics, step=0 if self.rounds == 1 else index)

    def _artifact(self, path: Path, folder: str | None = None) -> Path:
        if self.run is not None:
            self.run.log_artifact(path, folder or None)
        return path

    def sessions_loaded(self, train: Session, info: dict[str, float]) -> None:
        """Tag the run with the ``data/*`` values as soon as the sessions are known (tags, not
        metrics: constants of the data, or cache counters; #21 :func:`session_tags`)."""
        self._train = train
        if self.run is not None:
            self.run.set_tags(session_tags(info))

    def partitioned(self, index: int, partition: Partition, truth: TestGroundTruth,
                    descriptors: dict[str, Any] | None,
                    diagnostics: dict[str, float] | None = None) -> None:
        """Round ``index`` partitioned (before it trains). ``diagnostics``: further values of
        the round, full metric names (``partition/place_purity``...,
        :func:`vpcframe.discovery.diagnostics.round_diagnostics`)."""
        assert self._train is not None, "sessions_loaded comes first"
        metrics = {**partition_metrics(partition), **(diagnostics or {})}
        if self._previous is not None:
            metrics.update(partition_agreement(self._previous, partition.labels))
        self._previous = partition.labels
        self._pending = {**metrics, "round": float(index)}
        self._log(metrics, index)
        if self.rounds > 1:
            folder = names.round_folder(index, self.rounds)
            csv = self.job_dir / folder / names.PARTITION_ARTIFACT
            self._artifact(write_partition_csv(self._train, partition.labels, csv), folder)
            if descriptors is not None:
                record = self.job_dir / folder / names.DESCRIPTORS_ARTIFACT
                record.write_text(json.dumps(descriptors, indent=2, sort_keys=True))
                self._artifact(record, folder)
        if index == self.rounds:  # the final partition under the usual names
            self._artifact(write_partition_csv(self._train, partition.labels,
                                               self.job_dir / names.PARTITION_ARTIFACT))
            if self.plots.enabled:
                from vpcframe.plots.partition_map import plot_partition_map

                png = plot_partition_map(self._train.poses, partition.labels,
                                         self.job_dir / names.PARTITION_MAP_ARTIFACT,
                                         title=self.title)
                self._artifact(png, names.PLOTS_FOLDER)

    def evaluated(self, result: RoundResult) -> None:
        """Round ``result.index`` evaluated."""
        self._log(result.metrics, result.index)
        self.history.append({**self._pending, **result.metrics})

    def finished(self, result: ExperimentResult) -> list[Path]:
        """Write the finished experiment's files and log them; return the paths written, in
        order. Logs the run's last stage, ``[7/7] plots and artifacts``, and its closing line
        ``done in <s>s; outputs in <job_dir>``, timed from ``result.started``."""
        clock = StageClock(result.started)
        clock.start("plots and artifacts")
        job_dir = self.job_dir
        metrics_json = job_dir / names.METRICS_ARTIFACT
        metrics_json.write_text(json.dumps(result.metrics, indent=2, sort_keys=True))
        from vpcframe.metrics.per_class import per_class_table

        per_class_csv = job_dir / names.PER_CLASS_ARTIFACT
        per_class_table(result.ctx).to_csv(per_class_csv, index=False)
        artifacts: list[tuple[Path, str | None]] = [(metrics_json, None), (per_class_csv, None)]
        written = [metrics_json, per_class_csv]
        if len(result.rounds) > 1:
            written += self._discovery_history(result.history)
        if self.plots.enabled:
            from vpcframe.plots.evaluation import write_evaluation_plots

            for png in write_evaluation_plots(job_dir / names.PLOTS_FOLDER, result.ctx,
                                              result.train, result.test, seed=result.seed,
                                              gallery_classes=self.plots.gallery_classes):
                artifacts.append((Path(png), names.PLOTS_FOLDER))
                written.append(Path(png))
        # predictions.csv, test_logits.npy, plots/failure_gallery.png, the model (#22)
        from vpcframe.serving.record import record_predictions

        extra = record_predictions(result, self.run, self.tracking, self.plots.enabled)
        artifacts += extra
        written += [path for path, _ in extra]
        for path, folder in artifacts:
            self._artifact(path, folder)
        clock.done(job_dir)
        return written

    def _discovery_history(self, history: list[dict[str, float]]) -> list[Path]:
        """``discovery.csv`` (one row per round) and, plots enabled, ``plots/discovery.png``."""
        import pandas as pd

        table = pd.DataFrame(history)
        csv = self.job_dir / names.DISCOVERY_HISTORY_ARTIFACT
        table.to_csv(csv, index=False)
        paths = [self._artifact(csv)]
        if self.plots.enabled:
            from vpcframe.plots.discovery import plot_discovery

            png = plot_discovery(table, self.job_dir / names.DISCOVERY_PLOT_ARTIFACT,
                                 title=self.title)
            paths.append(self._artifact(png, names.PLOTS_FOLDER))
        return paths
