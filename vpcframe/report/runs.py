"""Selecting the runs of a report from an MLflow tracking store.

A report reads either every finished run of an experiment or the finished runs of one sweep:
its parent run's children (tag ``mlflow.parentRunId``) and the earlier runs that a resumed
sweep reused (:mod:`vpcframe.tracking.sweep_labels`). Sweep parents themselves (tag
``vpcframe.sweep_parent``) and runs that logged no ``test/`` metric are left out and counted.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Iterable

import numpy as np
import pandas as pd
from mlflow.entities import Run, ViewType
from mlflow.exceptions import MlflowException
from mlflow.tracking import MlflowClient

from vpcframe.config.resolvers import DEFAULT_DATABASE, sqlite_path, sqlite_uri
from vpcframe.report.columns import IDENTITIES, MetricColumn
from vpcframe.report.metric_columns import discover_columns
from vpcframe.tracking import names
from vpcframe.tracking.sweep_labels import reused_run_ids

#: Runs fetched per search request.
_PAGE_SIZE = 1000


class ReportError(Exception):
    """A report cannot be made (unknown experiment or run, no finished run, no database)."""


@dataclass(frozen=True)
class RunSelection:
    """The runs a report is made of.

    Attributes:
        experiment_name / experiment_id: the MLflow experiment the runs belong to.
        parent_run_id: the sweep parent given, else the parent all runs share, else ``None``.
        runs: one row per run: ``run_id``, ``run_name``, ``parent_run_id``, the identity
            columns (``strategy``, ``K``, ``seed``, ``extractor``, ``dataset``; NaN / None when a
            run lacks the param), one column per dotted param (``strategy.n_headings``: the
            logged string, None when a run lacks it) and the metric columns of ``metrics``
            (NaN when missing).
        skipped: runs left out (sweep parents, runs without test metrics), by reason.
        metrics: the paper's columns, then one per other ``test/`` metric any run logged
            (:func:`~vpcframe.report.metric_columns.discover_columns`).
        earlier: how many of ``runs`` a resumed sweep reused from earlier runs (not children).
    """

    experiment_name: str
    experiment_id: str
    parent_run_id: str | None
    runs: pd.DataFrame
    skipped: dict[str, int]
    metrics: tuple[MetricColumn, ...] = ()
    earlier: int = 0


def default_tracking_uri() -> str:
    """``$MLFLOW_TRACKING_URI`` when set, else ``sqlite:///<cwd>/outputs/mlflow.db``."""
    return os.environ.get("MLFLOW_TRACKING_URI") or sqlite_uri(f"outputs/{DEFAULT_DATABASE}")


def open_client(tracking_uri: str) -> MlflowClient:
    """A client of ``tracking_uri``. A ``sqlite:///`` URI must name an existing file: opening a
    missing one would silently create an empty database."""
    path = sqlite_path(tracking_uri)
    if path is not None and not path.is_file():
        raise ReportError(
            f"no MLflow database at {path} (from tracking URI {tracking_uri!r}); run an "
            f"experiment first, or pass --tracking-uri / set MLFLOW_TRACKING_URI"
        )
    return MlflowClient(tracking_uri=tracking_uri)


def select_runs(
    client: MlflowClient, experiment: str = "vpcframe", parent_run_id: str | None = None
) -> RunSelection:
    """The finished runs of ``experiment``, or the finished runs of the sweep ``parent_run_id``
    (its children and the earlier runs it reused; its own experiment is then used, whatever
    ``experiment`` says).

    Raises:
        ReportError: unknown experiment (the message lists the existing ones), unknown parent
            run, or no finished run to report.
    """
    if parent_run_id:
        parent = _get_run(client, parent_run_id)
        experiment_id = parent.info.experiment_id
        experiment_name = client.get_experiment(experiment_id).name
        filter_string = f"tags.`{names.PARENT_RUN_TAG}` = '{parent_run_id}'"
        where = f"children of run {parent_run_id} (experiment {experiment_name!r})"
        reused = reused_run_ids(parent.data.tags)
    else:
        found = client.get_experiment_by_name(experiment)
        if found is None or found.lifecycle_stage != "active":
            existing = sorted(e.name for e in client.search_experiments(ViewType.ACTIVE_ONLY))
            raise ReportError(
                f"no MLflow experiment named {experiment!r}; existing experiments: "
                f"{', '.join(map(repr, existing)) or '(none)'}"
            )
        experiment_id, experiment_name = found.experiment_id, found.name
        filter_string = ""
        where = f"experiment {experiment_name!r}"
        reused = []

    candidates = list(_search(client, experiment_id, filter_string))
    known = {run.info.run_id for run in candidates}
    if reused:  # the earlier runs a resumed sweep reused (deleted ones are not found)
        ids = ", ".join(f"'{run_id}'" for run_id in reused)
        candidates += [run for run in _search(client, experiment_id, f"attributes.run_id IN ({ids})")
                       if run.info.run_id not in known]
    finished = [run for run in candidates if run.info.status == "FINISHED"]
    skipped = {"sweep parent": 0, "no test metrics": 0}
    kept = []
    for run in finished:
        if run.data.tags.get(names.SWEEP_PARENT_TAG) == "true":
            skipped["sweep parent"] += 1
        elif not any(key.startswith(names.TEST_PREFIX) for key in run.data.metrics):
            skipped["no test metrics"] += 1
        else:
            kept.append(run)
    if not kept:
        statuses = pd.Series([run.info.status for run in candidates]).value_counts()
        seen = ", ".join(f"{n} {status}" for status, n in statuses.items()) or "no runs at all"
        raise ReportError(f"no finished runs with test metrics in {where} ({seen})")

    metrics = discover_columns({key for run in kept for key in run.data.metrics},
                               [run.data.params for run in kept])
    table = pd.DataFrame([_row(run, metrics) for run in kept])
    parents = set(table["parent_run_id"])
    common_parent = next(iter(parents)) if len(parents) == 1 else None
    return RunSelection(
        experiment_name=experiment_name,
        experiment_id=experiment_id,
        parent_run_id=parent_run_id or common_parent,
        runs=table,
        skipped={reason: n for reason, n in skipped.items() if n},
        metrics=metrics,
        earlier=sum(run.info.run_id not in known for run in kept),
    )


def _get_run(client: MlflowClient, run_id: str) -> Run:
    try:
        return client.get_run(run_id)
    except MlflowException as exc:
        raise ReportError(f"no MLflow run with id {run_id!r} in this tracking store") from exc


def _search(client: MlflowClient, experiment_id: str, filter_string: str) -> Iterable[Run]:
    token = None
    while True:
        page = client.search_runs(
            [experiment_id], filter_string=filter_string, run_view_type=ViewType.ACTIVE_ONLY,
            max_results=_PAGE_SIZE, order_by=["attributes.start_time ASC"], page_token=token,
        )
        yield from page
        token = page.token
        if not token:
            return


def _row(run: Run, metric_columns: Iterable[MetricColumn]) -> dict[str, object]:
    params, metrics = run.data.params, run.data.metrics
    row: dict[str, object] = {
        "run_id": run.info.run_id,
        "run_name": run.info.run_name,
        "parent_run_id": run.data.tags.get(names.PARENT_RUN_TAG),
    }
    for identity in IDENTITIES:
        value = params.get(identity.param)
        row[identity.key] = _number(value) if identity.numeric else value
    for key, value in sorted(params.items()):
        if "." in key:
            row[key] = value
    for column in metric_columns:
        row[column.key] = float(metrics.get(column.metric, np.nan))
    return row


def _number(text: str | None) -> float:
    """A numeric param as a float (``"50"`` → 50.0); NaN when missing or not a number."""
    try:
        return float(text) if text is not None else np.nan
    except ValueError:
        return np.nan
