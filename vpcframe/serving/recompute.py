"""``vpcframe-report --recompute NAMES``: score finished runs again from their logged
``predictions.csv``, ``test_logits.npy`` and ``partition.csv`` with metric plugins given by
entry-point name (default configs), e.g. a plugin installed after the runs; the values are
logged to each run as ``test/<key>`` (so the report that follows shows them). A run logged
before these files existed is reported and left alone.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from vpcframe.serving.predictions import LOGITS_ARTIFACT, PREDICTIONS_ARTIFACT, context_from_files
from vpcframe.tracking import names


def recompute_run(client, run_id: str, metrics: dict) -> dict[str, float]:
    """Score run ``run_id`` with ``metrics`` (``{name: Metric}``) from its files, log the
    ``test/<key>`` values to it and return them. Raises ``FileNotFoundError`` naming the run
    when its files are missing."""
    from mlflow.entities import Metric as MlflowMetric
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
    client.log_batch(run_id, metrics=[MlflowMetric(k, v, now, 0) for k, v in values.items()])
    return values


def recompute_runs(tracking_uri: str, experiment: str, parent_run: str | None,
                   metric_names: list[str]) -> int:
    """:func:`recompute_run` on every run the report would show; return how many were scored.
    Runs without the files are reported on stderr and skipped."""
    from vpcframe.plugins.registry import PluginError, get_registry
    from vpcframe.report.runs import ReportError, open_client, select_runs

    registry = get_registry()
    try:
        metrics = {name: registry.create("metric", {"name": name}) for name in metric_names}
    except (PluginError, ValueError) as exc:
        raise ReportError(f"--recompute: {exc}") from None
    client = open_client(tracking_uri)
    done = 0
    for run_id in select_runs(client, experiment, parent_run).runs["run_id"]:
        try:
            recompute_run(client, run_id, metrics)
            done += 1
        except FileNotFoundError as exc:
            print(f"vpcframe-report: warning: {exc}; skipped", file=sys.stderr)
    return done
