"""The discovery plot: SR@1, SR@5 and the localization median against the round.

Input is the per-round table that :class:`vpcframe.tracking.recorder.RunRecorder` writes as
``discovery.csv``: a ``round`` column (1..R) and metric columns named as in MLflow
(``test/sr_top1``, ``test/sr_top5``, ``test/loc_median_m``, ``partition/n_classes``). A metric
that was not computed is left out of the plot.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from vpcframe.plots.figure import new_figure, save

SR_COLUMNS = (("test/sr_top1", "SR@1", "#1f77b4"), ("test/sr_top5", "SR@5", "#ff7f0e"))
LOC_COLUMN = "test/loc_median_m"
CLASSES_COLUMN = "partition/n_classes"


def plot_discovery(table: pd.DataFrame, path: Path, title: str = "") -> Path:
    """Draw the metrics of each round (success rates left axis in [0, 1], localization median
    right axis in metres; the class count of each round labels the x ticks) and save a PNG."""
    if "round" not in table.columns or table.empty:
        raise ValueError("plot_discovery needs a non-empty table with a 'round' column")
    rounds = table["round"].astype(int).to_numpy()
    fig = new_figure(6.4, 4.0)
    ax = fig.add_subplot()
    handles = []
    for column, label, color in SR_COLUMNS:
        if column in table.columns:
            handles += ax.plot(rounds, table[column], "o-", color=color, label=label)
    ax.set_ylim(0.0, 1.0)
    ax.set_ylabel("success rate")
    ax.set_xlabel("round")
    ticks = [str(r) for r in rounds]
    if CLASSES_COLUMN in table.columns:
        ticks = [f"{r}\n{int(c)} cl." for r, c in zip(rounds, table[CLASSES_COLUMN])]
    ax.set_xticks(rounds, ticks)
    ax.grid(True, alpha=0.3)
    if LOC_COLUMN in table.columns:
        right = ax.twinx()
        handles += right.plot(rounds, table[LOC_COLUMN], "s--", color="#2ca02c",
                              label="localization median [m]")
        right.set_ylabel("localization median [m]")
        right.set_ylim(bottom=0.0)
    if handles:
        ax.legend(handles=handles, loc="best", fontsize=9)
    ax.set_title(f"{title} — discovery rounds".strip(" —"))
    return save(fig, path)
