"""``vpcframe-report --recompute NAMES``: score finished runs again from their
``predictions.csv``, ``test_logits.npy`` and ``partition.csv`` with metric plugins named by
entry point (default configs; one installed after the runs works) and log the ``test/<key>``
values to each run, before the report reads them (docs/PREDICT.md)."""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from vpcframe.serving.predictions import LOGITS_ARTIFACT, PREDICTIONS_ARTIFACT, context_from_files
from vpcframe.tracking import names


def recompute_run(client, run_id: str, metrics: dict) -> dict[str, float]:
    """Score run ``run_id`` with ``metrics`` (``{name: Metric}``), log and return the values;
    ``FileNotFoundError`` naming the run when its files are missing."""
    from mlflow.entities import Metric
    from mlflow.exceptions import MlflowException

    from vpcframe.stages.evaluate import score

    files = (PREDICTIONS_ARTIFACT, LOGITS_ARTIFACT, names.PARTITION_ARTIFACT)
    with tempfile.TemporaryDirectory() as tmp:
        try:
            paths = [Path(client.download_artifacts(run_id, f, tmp)) for f in files]
        except (MlflowException, OSError) as exc:
            raise FileNotFoundError(f"run {run_id} has no {' / '.join(files)} to recompute "
                                    f"from ({type(exc).__name__})") from None
        values = score(metrics, context_from_files(*paths))
    now = int(time.time() * 1000)
    client.log_batch(run_id, metrics=[Metric(k, v, now, 0) for k, v in values.items()])
    return values


def recompute_runs(tracking_uri: str, experiment: str, parent_run: str | None,
                   metric_names: list[str]) -> int:
    """:func:`recompute_run` on every run the report selects; runs without the files are
    reported on stderr and skipped. Returns how many were scored."""
    from vpcframe.plugins.registry import PluginError, get_registry
    from vpcframe.report.runs import ReportError, open_client, select_runs

    try:
        metrics = {name: get_registry().create("metric", {"name": name}) for name in metric_names}
    except (PluginError, ValueError) as exc:
        raise ReportError(f"--recompute: {exc}") from None
    client, done = open_client(tracking_uri), 0
    for run_id in select_runs(client, experiment, parent_run).runs["run_id"]:
        try:
            recompute_run(client, run_id, metrics)
            done += 1
        except FileNotFoundError as exc:
            print(f"vpcframe-report: warning: {exc}; skipped", file=sys.stderr)
    return done
