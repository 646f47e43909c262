"""Metric columns for every ``test/`` metric the runs logged, built-in or from a plugin.

The paper's columns (:data:`~vpcframe.report.columns.METRICS`) come first, always; every other
``test/<key>`` metric any run has follows, in key order, titled and formatted as the metric
plugin that produced it declares (:meth:`vpcframe.plugins.contracts.Metric.display`). The
plugins are found from the runs' params (``metrics.<entry>.name``) through the registry; a key
no installed plugin declares is shown with the key as title and 4 significant digits.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping

from vpcframe.plugins.contracts import MetricDisplay
from vpcframe.plugins.registry import PluginError, get_registry
from vpcframe.report.columns import METRICS, MetricColumn, count, fixed, percent
from vpcframe.tracking import names

#: Report keys that are not metrics (identity and bookkeeping columns).
_RESERVED = {"run_id", "run_name", "parent_run_id", "strategy", "K", "seed", "extractor", "dataset",
             "n_runs", "seeds"}


def natural_key(text: str) -> list:
    """Sort key comparing the digit runs of ``text`` as numbers: ``within_5m`` < ``within_25m``."""
    return [(0, int(part), "") if part.isdigit() else (1, 0, part)
            for part in re.split(r"(\d+)", text) if part]


def _general(value: float) -> str:
    return f"{value:.4g}"


def column_from_display(key: str, display: MetricDisplay | None) -> MetricColumn:
    """The report column of metric ``test/<key>`` shown as ``display`` (``None``: plain)."""
    column_key = key if key not in _RESERVED else f"{names.TEST_PREFIX}{key}"
    metric = f"{names.TEST_PREFIX}{key}"
    if display is None:
        return MetricColumn(column_key, key, metric, _general, key)
    label, better = display.label or display.title, display.better
    if display.unit == "share":
        return MetricColumn(column_key, display.title, metric, percent(display.digits),
                            f"{label} [%]" if not display.label else label, share=True,
                            better=better)
    if display.unit == "count":
        return MetricColumn(column_key, display.title, metric, count, label, better=better)
    if display.unit == "metres":
        return MetricColumn(column_key, display.title, metric, fixed(display.digits, " m"),
                            f"{label} [m]" if not display.label else label, better=better)
    return MetricColumn(column_key, display.title, metric, fixed(display.digits), label,
                        better=better)


def metric_plugin_names(params: Iterable[Mapping[str, str]]) -> list[str]:
    """Entry-point names of the metric plugins the runs used (params ``metrics.<x>.name``)."""
    found: dict[str, None] = {}
    for run_params in params:
        for key, value in run_params.items():
            parts = key.split(".")
            if len(parts) == 3 and parts[0] == "metrics" and parts[2] == "name" and value:
                found[value] = None
    return list(found)


def display_of(key: str, plugins: Iterable[str]) -> MetricDisplay | None:
    """The first declaration of ``key`` among the metric ``plugins`` (broken ones skipped)."""
    registry = get_registry()
    for name in plugins:
        try:
            display = registry.load("metric", name).display(key)
        except PluginError:
            continue
        if display is not None:
            return display
    return None


def discover_columns(metric_keys: Iterable[str],
                     params: Iterable[Mapping[str, str]]) -> tuple[MetricColumn, ...]:
    """:data:`METRICS`, then a column for each other ``test/`` key in ``metric_keys``."""
    known = {column.metric for column in METRICS}
    plugins = metric_plugin_names(params)
    prefix = names.TEST_PREFIX
    extra = sorted({k[len(prefix):] for k in metric_keys if k.startswith(prefix) and k not in known},
                   key=natural_key)  # plugins team (#24): loc_within_5m before loc_within_25m
    return (*METRICS, *(column_from_display(key, display_of(key, plugins)) for key in extra))
