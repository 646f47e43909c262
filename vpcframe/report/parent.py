"""What a sweep's parent run carries once its report is made (docs/TRACKING.md, "A sweep's
parent run"): Table 1 as its description, ``<group>/<metric>_mean|_std|_n`` metrics for the
headline metrics (``location/test/sr_top5_mean``), and a saved view of the runs table.

The group label is the strategy, then ``<key>-<value>`` for each other group key
(``location_K-50``), anything but letters, digits, ``_ - .`` replaced by ``_`` (MLflow keys also
allow ``/ : space``, but ``/`` separates the label and Windows refuses ``:``).

The view is what MLflow's "Share" button saves: an experiment tag
``mlflow.sharedViewState.<key>`` holding the page's state as JSON, opened by
``#/experiments/<id>/runs?viewStateShareKey=<key>`` (MLflow 3.18; tests/evaluation/
test_report_browser.py reads it in Chromium).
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

from vpcframe.report.markdown import markdown_table
from vpcframe.report.runs import RunSelection
from vpcframe.report.table import TEXT_HEADERS, display_groups, group_keys, grouped_table
from vpcframe.tracking import names

_NOT_IN_LABELS = re.compile(r"[^\w.\-]")


def group_label(row: pd.Series, keys: Sequence[str]) -> str:
    """``location`` or ``location_K-50`` (strategy first, then ``<short key>-<value>``)."""
    def text(key: str, value: object) -> str:
        value = int(value) if isinstance(value, float) and value.is_integer() else value
        return str(value) if key == "strategy" else f"{key.rsplit('.', 1)[-1]}-{value}"

    return "_".join(_NOT_IN_LABELS.sub("_", text(key, row[key])) for key in keys) or "all"


def summary_metrics(table: pd.DataFrame, keys: Sequence[str], selection: RunSelection) -> dict:
    """``<group>/<metric>_mean|_std|_n`` of every group of ``table`` (a :func:`grouped_table` by
    ``keys``) for :data:`~vpcframe.tracking.names.HEADLINE_METRICS`; NaN values left out."""
    headline = [c for c in selection.metrics if c.metric in names.HEADLINE_METRICS]
    out = {}
    for _, row in table.iterrows():
        for column in headline:
            for stat in ("mean", "std", "n"):
                value = row[f"{column.key}_{stat}"]
                if not math.isnan(value):
                    out[f"{group_label(row, keys)}/{column.metric}_{stat}"] = float(value)
    return out


def view_state(run_ids: Sequence[str]) -> dict:
    """The saved view: the runs ``run_ids`` grouped by ``vpcframe.strategy`` (the groups' mean),
    the headline metrics as columns, best top-5 SR first."""
    return {
        "searchFilter": f"attributes.run_id IN ({', '.join(repr(str(r)) for r in run_ids)})",
        "orderByKey": "metrics.`test/sr_top5`", "orderByAsc": False, "startTime": "ALL",
        "lifecycleFilter": "Active", "datasetsFilter": [], "modelVersionFilter": "All Runs",
        "selectedColumns": [f"tags.`{names.STRATEGY_TAG}`", f"tags.`{names.SEED_TAG}`",
                            *(f"metrics.`{m}`" for m in names.HEADLINE_METRICS)],
        "groupBy": {"aggregateFunction": "average",
                    "groupByKeys": [{"mode": "tag", "groupByData": names.STRATEGY_TAG}]},
        "runsHiddenMode": "SHOW_ALL", "columnOrder": [], "columnWidths": {}, "runsExpanded": {},
        "runsPinned": [], "runsHidden": [], "runsVisibilityMap": {}, "groupsExpanded": {},
        "viewMaximized": False, "runListHidden": False, "isAccordionReordered": False,
        "useGroupedValuesInCharts": True, "hideEmptyCharts": True, "autoRefreshEnabled": False,
        "globalLineChartConfig": {"xAxisKey": "step", "lineSmoothness": 0,
                                  "selectedXAxisMetricKey": ""},
    }


def description(selection: RunSelection, table: pd.DataFrame, view_url: str) -> str:
    """Table 1 (mean ± std over the seeds) in Markdown, the runs it covers, links to the saved
    view and to MLflow's compare view of the runs."""
    earlier = f", {selection.earlier} of them from earlier runs" if selection.earlier else ""
    ids = quote(json.dumps(list(selection.runs["run_id"]), separators=(",", ":")))
    compare = f"#/compare-runs?runs={ids}&experiments={quote(json.dumps([selection.experiment_id]))}"
    return "\n".join([
        f"**Table 1**: mean ± std over the seeds of {len(selection.runs)} finished runs{earlier}.",
        "", markdown_table(display_groups(table, selection.metrics[:7]), TEXT_HEADERS), "",
        f"Open [the runs grouped by strategy]({view_url}) · [compare the runs]({compare}). "
        "Metrics `<group>/<metric>_mean`, `_std`, `_n`; the full report (every metric, CSV, "
        "plots) is under the artifacts' `report/`."])


def log_parent_summary(client: MlflowClient, selection: RunSelection, group_by: Sequence[str]) -> dict:
    """Log the summary metrics, the saved view and the description (grouped by ``group_by``;
    empty: ``strategy``) to ``selection.parent_run_id``; return the metrics."""
    requested, run_id = list(group_by) or ["strategy"], selection.parent_run_id
    table = grouped_table(selection.runs, requested, selection.metrics)
    metrics = summary_metrics(table, group_keys(selection.runs, requested, selection.metrics),
                              selection)
    now = int(time.time() * 1000)
    items = [Metric(k, v, now, 0) for k, v in sorted(metrics.items())]
    for start in range(0, len(items), 1000):  # MLflow's limit per request
        client.log_batch(run_id, metrics=items[start:start + 1000])
    key = f"vpcframe-{run_id}"
    client.set_experiment_tag(selection.experiment_id, f"mlflow.sharedViewState.{key}",
                              json.dumps(view_state(list(selection.runs["run_id"]))))
    view = f"#/experiments/{selection.experiment_id}/runs?viewStateShareKey={key}"
    client.log_batch(run_id, tags=[RunTag(names.NOTE_TAG, description(selection, table, view)),
                                   RunTag(names.UI_VIEW_TAG, view)])
    return metrics
