"""The report's tables, as numbers (for CSV and plots) and as text (for Markdown and the terminal).

* :func:`run_table`: one row per run, in the paper's strategy order, then K and seed.
* :func:`grouped_table`: one row per group with the mean and sample std (ddof 1) of each metric
  over the group's runs (its seeds). Rows are never averaged across runs whose params differ:
  K, extractor, dataset and every other run param that varies among the runs (a plugin's
  ``strategy.n_headings``, ``model.lr``, ...) are added to the group keys; only ``seed`` and
  params that do not change results (``sweep_labels.RESULT_NEUTRAL``) are averaged over. A strategy's
  own settings that only differ because the strategies do (``strategy.kmeans`` is set by the
  appearance strategies only) are implied by the strategy column: neither table shows them
  beside it (:func:`strategy_settings`).

``metrics`` is the tuple of metric columns to show (default: the paper's
:data:`~vpcframe.report.columns.METRICS`; the report passes every metric the runs have).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import pandas as pd

from vpcframe.report.columns import (
    GROUP_KEYS,
    IDENTITY_PARAMS,
    METRICS,
    MISSING,
    MetricColumn,
    check_group_keys,
    format_mean_std,
    format_value,
    group_key_column,
    header_of,
    strategy_sort_key,
)
from vpcframe.tracking.sweep_labels import is_result_neutral

#: Identity columns a table is sorted by, in this order.
_SORT_KEYS = ("strategy", "K", "extractor", "dataset", "seed")
#: Headers of the text (left-aligned) columns of the display tables.
TEXT_HEADERS = ("Strategy", "extractor", "dataset", "run", "seeds")
#: Columns that become group keys whenever they vary among the runs.
_ALWAYS_SEPARATE = ("K", "extractor", "dataset")


def varying(runs: pd.DataFrame, keys: Sequence[str]) -> list[str]:
    """The ``keys`` (columns) with more than one distinct value (missing counts as a value)."""
    return [key for key in keys if runs[key].astype(str).nunique(dropna=False) > 1]


def strategy_settings(runs: pd.DataFrame, params: Sequence[str]) -> list[str]:
    """The ``params`` that only some strategies have (missing from every run of another one)
    and that are constant within each strategy: a strategy's own settings at their values
    (``strategy.kmeans``, ``strategy.n_init``, ...), told apart by the strategy column already."""
    if "strategy" not in runs.columns:
        return []
    by_strategy = [group for _, group in runs.groupby(runs["strategy"].astype(str), sort=False)]
    settings = []
    for param in params:
        if all(group[param].notna().any() for group in by_strategy):
            continue  # every strategy has it: a setting of the run, shown when it varies
        if all(group[param].astype(str).nunique(dropna=False) <= 1 for group in by_strategy):
            settings.append(param)
    return settings


def varying_params(runs: pd.DataFrame, metrics: Sequence[MetricColumn] = METRICS,
                   beside_strategy: bool = False) -> list[str]:
    """Param columns (dotted keys, not one of the ``metrics`` columns) that differ among
    ``runs``, other than the identity params and the result-neutral ones (``paths.``, ...), sorted.

    With ``beside_strategy`` (for tables that show the strategy), a strategy's own settings
    that only differ because the strategies differ (:func:`strategy_settings`) are left out.
    """
    shown = {metric.key for metric in metrics}
    params = [c for c in runs.columns
              if "." in c and c not in IDENTITY_PARAMS and not is_result_neutral(c)
              and c not in shown]
    params = varying(runs, params)
    if beside_strategy:
        implied = set(strategy_settings(runs, params))
        params = [param for param in params if param not in implied]
    return sorted(params)


def _sortable(column: pd.Series) -> pd.Series:
    """A param column as numbers when every present value is one (``"10"`` after ``"2"``)."""
    numbers = pd.to_numeric(column, errors="coerce")
    return numbers if numbers.notna().sum() == column.notna().sum() else column.astype(str)


def sort_runs(table: pd.DataFrame, extra: Sequence[str] = ()) -> pd.DataFrame:
    """``table`` sorted by strategy (paper order), K, extractor, dataset, ``extra``, seed."""
    keys = [key for key in (*_SORT_KEYS[:-1], *extra, "seed") if key in table.columns]
    extra_keys = [key for key in extra if key in table.columns]
    table = table.assign(**{f"_sort_{i}": _sortable(table[key]) for i, key in enumerate(extra_keys)})
    keys = [f"_sort_{extra_keys.index(k)}" if k in extra_keys else k for k in keys]
    if "strategy" in table.columns:
        rank = table["strategy"].map(lambda name: strategy_sort_key(str(name))[0])
        table = table.assign(_strategy_rank=rank)
        keys.insert(0, "_strategy_rank")
    ordered = table.sort_values(keys, kind="stable", na_position="last")
    temporary = ["_strategy_rank", *(f"_sort_{i}" for i in range(len(extra_keys)))]
    return ordered.drop(columns=temporary, errors="ignore").reset_index(drop=True)


def run_table(runs: pd.DataFrame, metrics: Sequence[MetricColumn] = METRICS) -> pd.DataFrame:
    """One row per run: run id and name, identity columns, the params that vary among the
    runs, metric columns (numbers)."""
    params = varying_params(runs, metrics, beside_strategy=True)
    columns = ["strategy", "K", "seed", "extractor", "dataset", *params]
    columns += [metric.key for metric in metrics] + ["run_name", "run_id"]
    return sort_runs(runs.reindex(columns=columns), params)


def group_keys(runs: pd.DataFrame, requested: Sequence[str],
               metrics: Sequence[MetricColumn] = METRICS) -> list[str]:
    """``requested`` (as columns) plus each of K / extractor / dataset and each run param that
    varies among ``runs``: identity keys first (in :data:`GROUP_KEYS` order), then params."""
    check_group_keys(requested)
    keys = [group_key_column(key) for key in dict.fromkeys(requested)]
    missing = [key for key in keys if key not in runs.columns]
    if missing:
        available = ", ".join(varying_params(runs, metrics)) or "(none varies)"
        raise ValueError(f"group_by: no run has the param(s) {missing}; params that vary among "
                         f"the runs: {available}")
    keys += [key for key in varying(runs, _ALWAYS_SEPARATE) if key not in keys]
    # With the strategy a key, its own settings split no group further: not shown as keys.
    params = varying_params(runs, metrics, beside_strategy="strategy" in keys)
    keys += [key for key in params if key not in keys]
    return [key for key in GROUP_KEYS if key in keys] + sorted(k for k in keys if k not in GROUP_KEYS)


def grouped_table(runs: pd.DataFrame, requested: Sequence[str],
                  metrics: Sequence[MetricColumn] = METRICS) -> pd.DataFrame:
    """One row per group: the keys, ``n_runs``, ``seeds`` (``"0,1,2"``) and for each metric
    ``<key>_mean``, ``<key>_std`` (NaN std for a single run) and ``<key>_n`` (runs with it)."""
    keys = group_keys(runs, requested, metrics)
    rows = []
    # dropna=False keeps runs whose K is missing (strategies without K) as their own group.
    for values, group in runs.groupby(keys, dropna=False, sort=False):
        values = values if isinstance(values, tuple) else (values,)
        row: dict[str, object] = dict(zip(keys, values))
        row["n_runs"] = len(group)
        row["seeds"] = ",".join(_text(seed) for seed in sorted(group["seed"]))
        for metric in metrics:
            data = group[metric.key].to_numpy(dtype=np.float64)
            present = data[~np.isnan(data)]
            row[f"{metric.key}_mean"] = present.mean() if len(present) else np.nan
            row[f"{metric.key}_std"] = present.std(ddof=1) if len(present) > 1 else np.nan
            row[f"{metric.key}_n"] = len(present)
        rows.append(row)
    return sort_runs(pd.DataFrame(rows), [k for k in keys if k not in GROUP_KEYS])


def display_runs(table: pd.DataFrame, constant: Sequence[str] = (),
                 metrics: Sequence[MetricColumn] = METRICS) -> pd.DataFrame:
    """``run_table`` as text: Strategy, #Class, top-5 SR, top-1 NSR, Loss, then the extra
    metrics, then K, seed, extractor and dataset (those in ``constant`` left out), the varying
    params and the run."""
    out = pd.DataFrame({"Strategy": table["strategy"].map(_text)})
    for metric in metrics:
        out[metric.header] = [format_value(metric, v) for v in table[metric.key]]
    shown = {metric.key for metric in metrics}
    params = [c for c in table.columns if "." in c and c not in shown]
    for key in ("K", "seed", "extractor", "dataset", *params):
        if key not in constant:
            out[header_of(key)] = table[key].map(_text)
    out["run"] = table["run_name"].map(_text)
    return out


def display_groups(table: pd.DataFrame, metrics: Sequence[MetricColumn] = METRICS) -> pd.DataFrame:
    """``grouped_table`` as text: group keys, every metric as ``mean ± std``, runs, seeds."""
    keys = [key for key in GROUP_KEYS if key in table.columns]
    stats = {f"{metric.key}_{s}" for metric in metrics for s in ("mean", "std", "n")}
    keys += [c for c in table.columns if "." in c and c not in stats]
    out = pd.DataFrame({header_of(key): table[key].map(_text) for key in keys})
    for metric in metrics:
        out[metric.header] = [
            format_mean_std(metric, mean, std)
            for mean, std in zip(table[f"{metric.key}_mean"], table[f"{metric.key}_std"])
        ]
    out["runs"] = table["n_runs"].astype(str)
    out["seeds"] = table["seeds"]
    return out


def _text(value: object) -> str:
    if value is None or (isinstance(value, float) and np.isnan(value)):
        return MISSING
    if isinstance(value, float) and value.is_integer():
        return str(int(value))
    return str(value)
