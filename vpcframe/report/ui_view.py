"""A saved view of a sweep in the MLflow UI's runs table: its runs, grouped by strategy (the
groups' mean), the headline metrics as the first columns, best top-5 SR first.

MLflow's "Share" button stores a view as the experiment tag ``mlflow.sharedViewState.<key>``
(JSON of the page's search facets and UI state) and opens it from
``#/experiments/<id>/runs?viewStateShareKey=<key>``; :func:`share_sweep_view` writes such a tag
for a sweep's parent run, so its description can link to the view (checked against the UI of
MLflow 3.18 by tests/evaluation/test_report_browser.py).
"""

from __future__ import annotations

import json
from typing import Sequence

from mlflow.tracking import MlflowClient

from vpcframe.tracking import names

#: Experiment tag prefix MLflow's UI reads a shared view from.
SHARED_VIEW_TAG_PREFIX = "mlflow.sharedViewState."
#: The runs of one view are named in its filter up to this many (else: by the sweep tag).
_MAX_LISTED_RUNS = 150


def view_state(run_ids: Sequence[str], sweep: str | None, group_tag: str) -> dict:
    """The view's JSON state: ``run_ids`` (or, for more than :data:`_MAX_LISTED_RUNS`, the runs
    tagged ``vpcframe.sweep = sweep``), grouped by the tag ``group_tag``."""
    if len(run_ids) <= _MAX_LISTED_RUNS or not sweep:
        listed = ", ".join(f"'{run_id}'" for run_id in run_ids)
        search = f"attributes.run_id IN ({listed})"
    else:
        search = f"tags.`{names.SWEEP_TAG}` = '{sweep}'"
    columns = [f"tags.`{names.STRATEGY_TAG}`", f"tags.`{names.SEED_TAG}`",
               *(f"metrics.`{metric}`" for metric in names.HEADLINE_METRICS)]
    return {
        "searchFilter": search, "orderByKey": "metrics.`test/sr_top5`", "orderByAsc": False,
        "startTime": "ALL", "lifecycleFilter": "Active", "datasetsFilter": [],
        "modelVersionFilter": "All Runs",
        "selectedColumns": columns, "columnOrder": [], "columnWidths": {}, "runsExpanded": {},
        "runsPinned": [], "runsHidden": [], "runsVisibilityMap": {}, "runsHiddenMode": "SHOW_ALL",
        "viewMaximized": False, "runListHidden": False, "isAccordionReordered": False,
        "useGroupedValuesInCharts": True, "hideEmptyCharts": True,
        "groupBy": {"aggregateFunction": "average",
                    "groupByKeys": [{"mode": "tag", "groupByData": group_tag}]},
        "groupsExpanded": {}, "autoRefreshEnabled": False,
        "globalLineChartConfig": {"xAxisKey": "step", "lineSmoothness": 0,
                                  "selectedXAxisMetricKey": ""},
    }


def share_sweep_view(client: MlflowClient, experiment_id: str, parent_run_id: str,
                     run_ids: Sequence[str], sweep: str | None) -> str:
    """Store the view of the sweep ``parent_run_id`` (its runs ``run_ids``) as an experiment
    tag; return the view's URL relative to the UI's root (``#/experiments/1/runs?...``)."""
    key = f"vpcframe-{parent_run_id}"
    state = view_state(run_ids, sweep, names.STRATEGY_TAG)
    client.set_experiment_tag(experiment_id, SHARED_VIEW_TAG_PREFIX + key, json.dumps(state))
    return f"#/experiments/{experiment_id}/runs?viewStateShareKey={key}"
