"""The records of a finished experiment: its job folder's result files and its MLflow run's
artifacts, written from the :class:`~vpcframe.pipeline.ExperimentResult` alone.

:func:`vpcframe.pipeline.run_experiment` returns the result; :func:`record_experiment` then
writes and logs (a run given)

- ``metrics.json``: the result's ``test/*`` and ``partition/*`` values;
- ``per_class.csv``: :func:`vpcframe.metrics.per_class.per_class_table` of the final round;
- with several discovery rounds, ``discovery.csv`` and (plots enabled) ``plots/discovery.png``
  (:func:`vpcframe.discovery.tracking.write_discovery_history`);
- with ``plots.enabled``, the evaluation plots under ``plots/``
  (:func:`vpcframe.plots.evaluation.write_evaluation_plots`).

The metric values themselves reached the run during the rounds (see ``run_experiment``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from vpcframe.config.schema import PlotsConfig
from vpcframe.discovery.tracking import write_discovery_history
from vpcframe.tracking import names
from vpcframe.tracking.mlflow_run import JobRun
from vpcframe.tracking.progress import StageClock

if TYPE_CHECKING:
    from vpcframe.pipeline import ExperimentResult

#: The job folder's copy of the results table.
METRICS_FILE = "metrics.json"


def record_experiment(result: ExperimentResult, run: JobRun | None,
                      plots: PlotsConfig, tracking: Any = None) -> list[Path]:
    """Write the finished experiment's files into ``result.job_dir`` and log them to ``run``
    (``None``: files only); ``plots`` is the run's ``plots`` section (``ExperimentParts.plots``),
    ``tracking`` its ``tracking`` section (``log_model``, ``register_model``).
    Returns the paths written, in order.

    Logs the run's last stage, ``[7/7] plots and artifacts``, and its closing line ``done in
    <s>s; outputs in <job_dir>``, timed from ``result.started``.
    """
    clock = StageClock(result.started)
    clock.start("plots and artifacts")
    job_dir = Path(result.job_dir)
    metrics_json = job_dir / METRICS_FILE
    metrics_json.write_text(json.dumps(result.metrics, indent=2, sort_keys=True))
    from vpcframe.metrics.per_class import per_class_table

    per_class_csv = job_dir / names.PER_CLASS_ARTIFACT
    per_class_table(result.ctx).to_csv(per_class_csv, index=False)
    artifacts = [(metrics_json, None), (per_class_csv, None)]
    written = [metrics_json, per_class_csv]
    if len(result.rounds) > 1:
        written += write_discovery_history(result.history, job_dir, run, plots.enabled,
                                           title=result.title)
    if plots.enabled:
        from vpcframe.plots.evaluation import write_evaluation_plots

        for png in write_evaluation_plots(job_dir / "plots", result.ctx, result.train, result.test,
                                          seed=result.seed, gallery_classes=plots.gallery_classes):
            artifacts.append((Path(png), "plots"))
            written.append(Path(png))
    # predictions.csv, test_logits.npy, plots/failure_gallery.png, the model (issue #22)
    from vpcframe.serving.record import record_predictions

    extra = record_predictions(result, run, tracking, plots.enabled)
    artifacts += extra
    written += [path for path, _ in extra]
    if run is not None:
        for path, artifact_path in artifacts:
            run.log_artifact(path, artifact_path)
    clock.done(job_dir)
    return written
