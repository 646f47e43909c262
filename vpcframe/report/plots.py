"""The report's plots, from the per-run table (:func:`vpcframe.report.table.run_table`).

* ``bars_<metric>.png``: one bar per strategy (grouped by K when the runs vary K), the mean over
  the runs, the sample std as an error bar and each run as a dot;
* ``vs_K_sr_top5.png`` and ``vs_K_loc_median_m.png`` when the runs vary K: one line per
  strategy, the mean over seeds with its std.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from vpcframe.plots.figure import new_figure, save
from vpcframe.report.columns import METRIC_BY_KEY, METRICS, MetricColumn, strategy_sort_key

#: Metrics plotted against K.
VS_K_METRICS = ("sr_top5", "loc_median_m")


def write_report_plots(out_dir: Path, runs: pd.DataFrame,
                       metrics: Sequence[MetricColumn] = METRICS) -> list[Path]:
    """All report plots for ``runs`` under ``out_dir``; the vs-K plots only when at least two
    distinct K values are present. Metrics no run has are skipped."""
    out_dir = Path(out_dir)
    paths = []
    for metric in metrics:
        if runs[metric.key].notna().any():
            paths.append(plot_bars(out_dir / f"bars_{metric.key}.png", runs, metric))
    if runs["K"].dropna().nunique() >= 2:
        for key in VS_K_METRICS:
            if runs[key].notna().any():
                paths.append(plot_vs_k(out_dir / f"vs_K_{key}.png", runs, METRIC_BY_KEY[key]))
    return paths


def _scale(metric: MetricColumn) -> float:
    """Factor of a metric on its plot axis (shares are drawn as percentages)."""
    return 100.0 if metric.share else 1.0


def _strategies(runs: pd.DataFrame) -> list[str]:
    return sorted(runs["strategy"].astype(str).unique(), key=strategy_sort_key)


def plot_bars(path: Path, runs: pd.DataFrame, metric: MetricColumn) -> Path:
    """Bar chart of ``metric`` by strategy (and by K, side by side, when K varies)."""
    factor = _scale(metric)
    strategies = _strategies(runs)
    ks = sorted(runs["K"].dropna().unique())
    hues: list[float | None] = list(ks) if len(ks) > 1 else [None]
    if len(ks) > 1 and runs["K"].isna().any():
        hues.append(np.nan)  # strategies without K
    width = 0.8 / len(hues)
    fig = new_figure(max(5.0, 1.3 * len(strategies) * max(1.0, len(hues) / 2) + 2), 4.2)
    ax = fig.subplots()
    labelled: set[int] = set()
    for h, hue in enumerate(hues):
        for s, strategy in enumerate(strategies):
            values = _select(runs, strategy, hue)[metric.key].dropna().to_numpy() * factor
            if len(values) == 0:
                continue
            x = s - 0.4 + width * (h + 0.5)
            std = values.std(ddof=1) if len(values) > 1 else 0.0
            legend = _hue_label(hue) if h not in labelled else None
            labelled.add(h)
            ax.bar(x, values.mean(), width * 0.9, yerr=std, color=f"C{h % 10}", alpha=0.8,
                   capsize=3, label=legend)
            ax.scatter(np.full(len(values), x), values, s=12, color="black", zorder=3)
    ax.set_xticks(range(len(strategies)), strategies, rotation=15 if len(strategies) > 3 else 0)
    ax.set_ylabel(metric.label)
    ax.set_title(f"{metric.header} by strategy (bar: mean, line: std, dots: runs)", fontsize=10)
    ax.grid(True, axis="y", alpha=0.3)
    if hues != [None]:
        ax.legend(title="K", fontsize=8)
    return save(fig, path)


def _select(runs: pd.DataFrame, strategy: str, hue: float | None) -> pd.DataFrame:
    """The runs of ``strategy`` at K = ``hue`` (``None``: any K; NaN: runs without K)."""
    mask = runs["strategy"].astype(str) == strategy
    if hue is not None:
        mask &= runs["K"].isna() if np.isnan(hue) else runs["K"] == hue
    return runs[mask]


def _hue_label(hue: float | None) -> str | None:
    if hue is None:
        return None
    return "no K" if np.isnan(hue) else f"{hue:g}"


def plot_vs_k(path: Path, runs: pd.DataFrame, metric: MetricColumn) -> Path:
    """``metric`` against K, one line per strategy (mean over seeds, std as error bars)."""
    factor = _scale(metric)
    data = runs.dropna(subset=["K", metric.key])
    fig = new_figure(6.5, 4.5)
    ax = fig.subplots()
    for strategy in _strategies(data):
        rows = data[data["strategy"].astype(str) == strategy]
        stats = rows.groupby("K")[metric.key].agg(["mean", "std", "count"]).sort_index()
        ax.errorbar(stats.index, stats["mean"] * factor, yerr=stats["std"].fillna(0) * factor,
                    marker="o", capsize=3, label=strategy)
    ks = data["K"].to_numpy()
    if ks.min() > 0 and ks.max() / ks.min() >= 10:
        ax.set_xscale("log")
    ax.set_xlabel("K (requested number of classes)")
    ax.set_ylabel(metric.label)
    ax.set_title(f"{metric.header} against K (mean ± std over seeds)", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(title="strategy", fontsize=8, loc="best")
    return save(fig, path)
