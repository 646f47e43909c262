"""The report's tables, as numbers (for CSV and plots) and as text (for Markdown and the terminal).

* :func:`run_table`: one row per run, in the paper's strategy order, then K and seed.
* :func:`grouped_table`: one row per group with the mean and sample std (ddof 1) of each metric
  over the group's runs (its seeds). Rows are never averaged across different values of K,
  extractor or dataset: whichever of those varies among the runs is added to the group keys.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import pandas as pd

from vpcframe.report.columns import (
    GROUP_KEYS,
    IDENTITY_BY_KEY,
    METRICS,
    MISSING,
    check_group_keys,
    format_mean_std,
    format_value,
    strategy_sort_key,
)

#: Identity columns a table is sorted by, in this order.
_SORT_KEYS = ("strategy", "K", "extractor", "dataset", "seed")
#: Headers of the text (left-aligned) columns of the display tables.
TEXT_HEADERS = ("Strategy", "extractor", "dataset", "run", "seeds")
#: Columns that become group keys whenever they vary among the runs.
_ALWAYS_SEPARATE = ("K", "extractor", "dataset")


def varying(runs: pd.DataFrame, keys: Sequence[str]) -> list[str]:
    """The identity ``keys`` with more than one distinct value (missing counts as a value)."""
    return [key for key in keys if runs[key].astype(str).nunique(dropna=False) > 1]


def sort_runs(table: pd.DataFrame) -> pd.DataFrame:
    """``table`` sorted by strategy (paper order), K, extractor, dataset and seed."""
    keys = [key for key in _SORT_KEYS if key in table.columns]
    if "strategy" in table.columns:
        rank = table["strategy"].map(lambda name: strategy_sort_key(str(name))[0])
        table = table.assign(_strategy_rank=rank)
        keys.insert(0, "_strategy_rank")
    ordered = table.sort_values(keys, kind="stable", na_position="last")
    return ordered.drop(columns="_strategy_rank", errors="ignore").reset_index(drop=True)


def run_table(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per run: run id and name, identity columns, metric columns (numbers)."""
    columns = ["strategy", "K", "seed", "extractor", "dataset"]
    columns += [metric.key for metric in METRICS] + ["run_name", "run_id"]
    return sort_runs(runs[columns])


def group_keys(runs: pd.DataFrame, requested: Sequence[str]) -> list[str]:
    """``requested`` plus each of K / extractor / dataset that varies among ``runs``."""
    check_group_keys(requested)
    keys = list(dict.fromkeys(requested))
    keys += [key for key in varying(runs, _ALWAYS_SEPARATE) if key not in keys]
    return [key for key in GROUP_KEYS if key in keys]


def grouped_table(runs: pd.DataFrame, requested: Sequence[str]) -> pd.DataFrame:
    """One row per group: the keys, ``n_runs``, ``seeds`` (``"0,1,2"``) and for each metric
    ``<key>_mean`` and ``<key>_std`` (NaN std for a single run)."""
    keys = group_keys(runs, requested)
    rows = []
    # dropna=False keeps runs whose K is missing (strategies without K) as their own group.
    for values, group in runs.groupby(keys, dropna=False, sort=False):
        values = values if isinstance(values, tuple) else (values,)
        row: dict[str, object] = dict(zip(keys, values))
        row["n_runs"] = len(group)
        row["seeds"] = ",".join(_text(seed) for seed in sorted(group["seed"]))
        for metric in METRICS:
            data = group[metric.key].to_numpy(dtype=np.float64)
            present = data[~np.isnan(data)]
            row[f"{metric.key}_mean"] = present.mean() if len(present) else np.nan
            row[f"{metric.key}_std"] = present.std(ddof=1) if len(present) > 1 else np.nan
        rows.append(row)
    return sort_runs(pd.DataFrame(rows))


def display_runs(table: pd.DataFrame, constant: Sequence[str] = ()) -> pd.DataFrame:
    """``run_table`` as text: Strategy, #Class, top-5 SR, top-1 NSR, Loss, then the extra
    metrics, then K, seed, extractor and dataset (those in ``constant`` left out) and the run."""
    out = pd.DataFrame({"Strategy": table["strategy"].map(_text)})
    for metric in METRICS:
        out[metric.header] = [format_value(metric, v) for v in table[metric.key]]
    for key in ("K", "seed", "extractor", "dataset"):
        if key not in constant:
            out[IDENTITY_BY_KEY[key].header] = table[key].map(_text)
    out["run"] = table["run_name"].map(_text)
    return out


def display_groups(table: pd.DataFrame) -> pd.DataFrame:
    """``grouped_table`` as text: group keys, every metric as ``mean ± std``, runs, seeds."""
    keys = [key for key in GROUP_KEYS if key in table.columns]
    out = pd.DataFrame({IDENTITY_BY_KEY[key].header: table[key].map(_text) for key in keys})
    for metric in METRICS:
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

