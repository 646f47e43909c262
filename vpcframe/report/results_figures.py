"""The results page's figures (``vpcframe/report/results_page.py``): SR@5 against the class
count per arm, and SR@5 by discovery round; mean ± 95 % t-interval over seeds, PNG files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from vpcframe.report.seed_stats import interval, target_label


def _axes():
    """A 7 × 4.5 in Agg figure and its axes (``vpcframe/plots/figure.py``; matplotlib is
    imported here, not when the page module is)."""
    from vpcframe.plots.figure import new_figure

    fig = new_figure(7, 4.5, layout="tight")
    return fig, fig.subplots()


def _finish(fig, ax, path: Path, legend_size: int) -> Path:
    """Success-rate axis 0–100 % (CI tails beyond are cut), grid and legend; saved as PNG."""
    from vpcframe.plots.figure import save

    ax.set_ylim(0, 100)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=legend_size)
    return save(fig, path)


def world_figure(runs: pd.DataFrame, world: str, path: Path) -> Path:
    """SR@5 (mean ± 95 % CI over seeds) against the mean class count, one line per arm."""
    fig, ax = _axes()
    for arm, g in runs.groupby("arm", sort=True):
        pts = [(interval(t["n_classes"])[0], *interval(t["sr_top5"]))
               for _, t in g.groupby("target", dropna=False)]
        pts.sort()
        x, y, e = (np.array(v, dtype=float) for v in zip(*pts))
        ax.errorbar(x, y, yerr=np.nan_to_num(e), marker="o", capsize=3, label=arm)
    ax.set(xlabel="number of classes (mean over seeds)", ylabel="top-5 success rate [%]",
           title=f"world {world}: SR@5, mean ± 95 % CI over seeds")
    return _finish(fig, ax, path, legend_size=8)


def rounds_figure(history: pd.DataFrame, world: str, path: Path) -> Path:
    """SR@5 (mean ± 95 % CI over seeds) against the round, one line per (arm, class count) of
    the multi-round runs of one world (:func:`load_round_history`)."""
    fig, ax = _axes()
    groups = history.groupby(["arm", "target"], dropna=False, sort=True)
    for line, ((arm, target), g) in enumerate(groups):
        pts = sorted((int(index), *interval(r["sr_top5"])) for index, r in g.groupby("round"))
        x, y, e = (np.array(v, dtype=float) for v in zip(*pts))
        shift = 0.04 * (line - (groups.ngroups - 1) / 2)  # side by side: the bars stay readable
        ax.errorbar(x + shift, y, yerr=np.nan_to_num(e), marker="o", capsize=3,
                    label=f"{arm} ({target_label(target)} classes)")
    ax.set(xlabel="discovery round", ylabel="top-5 success rate [%]",
           title=f"world {world}: SR@5 by round, mean ± 95 % CI over seeds")
    ax.set_xticks(sorted(history["round"].unique()))
    return _finish(fig, ax, path, legend_size=7)
