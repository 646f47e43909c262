"""What a sweep's parent run carries once its report is made: one metric per group and
headline metric, and Table 1 as the run's description.

Metric keys are ``<group>/<metric>_<stat>``: ``location/test/sr_top5_mean``, ``..._std``
(sample std, ddof 1; only for two runs or more) and ``..._n`` (runs with the metric). The group
label is the strategy, then ``<key>-<value>`` for each other group key (``location_K-50``),
with characters other than letters, digits, ``_ - .`` replaced by ``_`` (MLflow keys also
allow ``/ : space``; ``/`` separates the label, ``:`` is refused on Windows). Sorted by key,
a group's metrics stay together; the UI's metric filter ``sr_top5_mean`` shows one per group.
"""

from __future__ import annotations

import json
import math
import re
import time
from typing import Sequence
from urllib.parse import quote

import pandas as pd
from mlflow.entities import Metric, RunTag
from mlflow.tracking import MlflowClient

from vpcframe.report.columns import MetricColumn
from vpcframe.report.markdown import markdown_table
from vpcframe.report.runs import RunSelection
from vpcframe.report.table import TEXT_HEADERS, display_groups, group_keys, grouped_table
from vpcframe.report.ui_view import share_sweep_view
from vpcframe.tracking import names

#: Characters kept in a group label.
_NOT_IN_LABELS = re.compile(r"[^\w.\-]")
#: Metrics logged per request (MLflow accepts 1000).
_BATCH = 1000


def group_label(row: pd.Series, keys: Sequence[str]) -> str:
    """``location`` or ``location_K-50`` (strategy first, then ``<short key>-<value>``)."""
    parts = []
    for key in keys:
        value = row[key]
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        text = str(value) if key == "strategy" else f"{key.rsplit('.', 1)[-1]}-{value}"
        parts.append(_NOT_IN_LABELS.sub("_", text))
    return "_".join(parts) or "all"


def headline_columns(metrics: Sequence[MetricColumn]) -> list[MetricColumn]:
    """The report columns of :data:`vpcframe.tracking.names.HEADLINE_METRICS`, in that order."""
    by_metric = {column.metric: column for column in metrics}
    return [by_metric[m] for m in names.HEADLINE_METRICS if m in by_metric]


def summary_metrics(table: pd.DataFrame, keys: Sequence[str],
                    metrics: Sequence[MetricColumn]) -> dict[str, float]:
    """``<group>/<metric>_mean|_std|_n`` of every group of ``table`` (a :func:`grouped_table`
    by ``keys``) for the headline ``metrics``; a NaN mean or std is left out."""
    out: dict[str, float] = {}
    for _, row in table.iterrows():
        label = group_label(row, keys)
        for column in headline_columns(metrics):
            for stat in ("mean", "std", "n"):
                value = row[f"{column.key}_{stat}"]
                if not (value is None or math.isnan(value)):
                    out[f"{label}/{column.metric}_{stat}"] = float(value)
    return out


def summary_table(selection: RunSelection, group_by: Sequence[str]) -> tuple[pd.DataFrame, list[str]]:
    """The grouped table of the parent's summary (``group_by``; empty: ``strategy``) and its
    group key columns."""
    requested = list(group_by) or ["strategy"]
    table = grouped_table(selection.runs, requested, selection.metrics)
    return table, group_keys(selection.runs, requested, selection.metrics)


def compare_url(selection: RunSelection) -> str:
    """The UI's compare view of the sweep's runs (relative to the UI's root)."""
    runs = quote(json.dumps(list(selection.runs["run_id"]), separators=(",", ":")))
    return f"#/compare-runs?runs={runs}&experiments={quote(json.dumps([selection.experiment_id]))}"


def description(selection: RunSelection, table: pd.DataFrame, view_url: str | None = None) -> str:
    """The parent run's description: Table 1 (mean ± std over the seeds) as Markdown, with the
    runs it covers, links to the UI's views of them and where the full report is."""
    earlier = f", {selection.earlier} of them from earlier runs" if selection.earlier else ""
    shown = display_groups(table, selection.metrics[:7])
    view = f"[the runs grouped by strategy]({view_url}) · " if view_url else ""
    return "\n".join([
        f"**Table 1**: mean ± std over the seeds of {len(selection.runs)} finished runs{earlier}.",
        "",
        markdown_table(shown, TEXT_HEADERS),
        "",
        f"Open {view}[compare the runs]({compare_url(selection)}). Metrics "
        "`<group>/<metric>_mean`, `_std`, `_n`; the full report (every metric, CSV, plots) is "
        "under the artifacts' `report/`.",
    ])


def log_parent_summary(client: MlflowClient, selection: RunSelection,
                       group_by: Sequence[str]) -> dict[str, float]:
    """Log :func:`summary_metrics` and :func:`description` to ``selection.parent_run_id``;
    return the metrics."""
    table, keys = summary_table(selection, group_by)
    metrics = summary_metrics(table, keys, selection.metrics)
    now = int(time.time() * 1000)
    items = [Metric(key, value, now, 0) for key, value in sorted(metrics.items())]
    run_id = selection.parent_run_id
    for start in range(0, len(items), _BATCH):
        client.log_batch(run_id, metrics=items[start:start + _BATCH])
    parent_tags = client.get_run(run_id).data.tags
    view = share_sweep_view(client, selection.experiment_id, run_id, list(selection.runs["run_id"]),
                            parent_tags.get(names.SWEEP_TAG))
    client.log_batch(run_id, tags=[RunTag(names.NOTE_TAG, description(selection, table, view)),
                                   RunTag(names.UI_VIEW_TAG, view)])
    return metrics
