"""Plain Markdown tables (no extra dependency), aligned so they read well in a terminal too, and
the best value of each metric column marked in bold."""

from __future__ import annotations

import math
from typing import Collection, Sequence

import pandas as pd

#: Written under a table whose best values are marked.
BEST_NOTE = ("**Bold**: the best value of its column (higher or lower is better, as the metric "
             "declares: `MetricDisplay.better`).")


def markdown_table(table: pd.DataFrame, left: Collection[str] = ()) -> str:
    """A GitHub-flavoured Markdown table of ``table`` (cells as ``str``), columns padded to
    equal width (at least 3, so every delimiter cell holds hyphens: ``---``, ``--:``); the first
    column and those named in ``left`` left-aligned, the others right-aligned (numbers). A ``|``
    inside a cell is escaped."""
    headers = [_cell(h) for h in table.columns]
    cells = [[_cell(v) for v in row] for row in table.itertuples(index=False, name=None)]
    widths = [max([3, len(h)] + [len(row[i]) for row in cells]) for i, h in enumerate(headers)]
    is_left = [i == 0 or h in left for i, h in enumerate(table.columns)]

    def line(values: list[str]) -> str:
        padded = [
            v.ljust(w) if lft else v.rjust(w) for v, w, lft in zip(values, widths, is_left)
        ]
        return "| " + " | ".join(padded) + " |"

    rule = ["-" * w if lft else "-" * (w - 1) + ":" for w, lft in zip(widths, is_left)]
    return "\n".join([line(headers), "| " + " | ".join(rule) + " |", *map(line, cells)])


def _cell(value: object) -> str:
    return str(value).replace("|", "\\|")


def mark_best(shown: pd.DataFrame, table: pd.DataFrame, metrics: Sequence[object],
              grouped: bool = False) -> pd.DataFrame:
    """``shown`` (the text table) with the best cell of each metric column in bold.

    ``table`` holds the numbers behind it, row for row (``<key>`` per run, ``<key>_mean`` when
    ``grouped``); a metric column (``header``, ``key``, ``better``) whose ``better`` is
    ``"higher"`` or ``"lower"`` gets its best value marked (ties all marked), unless fewer than
    two rows have a value or all values are equal.
    """
    out = shown.copy()
    for metric in metrics:
        better = getattr(metric, "better", "")
        column = f"{metric.key}_mean" if grouped else metric.key
        if better not in ("higher", "lower") or metric.header not in out or column not in table:
            continue
        values = [float(v) if v is not None else math.nan for v in table[column]]
        finite = [v for v in values if math.isfinite(v)]
        if len(finite) < 2 or min(finite) == max(finite):
            continue
        best = max(finite) if better == "higher" else min(finite)
        out[metric.header] = [f"**{text}**" if value == best else text
                              for text, value in zip(out[metric.header], values)]
    return out
