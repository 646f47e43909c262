"""Plain Markdown tables (no extra dependency), aligned so they read well in a terminal too."""

from __future__ import annotations

from typing import Collection

import pandas as pd


def markdown_table(table: pd.DataFrame, left: Collection[str] = ()) -> str:
    """A GitHub-flavoured Markdown table of ``table`` (cells as ``str``), columns padded to
    equal width; the first column and those named in ``left`` left-aligned, the others
    right-aligned (numbers)."""
    headers = [str(h) for h in table.columns]
    cells = [[str(v) for v in row] for row in table.itertuples(index=False, name=None)]
    widths = [max([len(h)] + [len(row[i]) for row in cells]) for i, h in enumerate(headers)]
    is_left = [i == 0 or h in left for i, h in enumerate(headers)]

    def line(values: list[str]) -> str:
        padded = [
            v.ljust(w) if lft else v.rjust(w) for v, w, lft in zip(values, widths, is_left)
        ]
        return "| " + " | ".join(padded) + " |"

    rule = ["-" * w if lft else "-" * (w - 1) + ":" for w, lft in zip(widths, is_left)]
    return "\n".join([line(headers), "| " + " | ".join(rule) + " |", *map(line, cells)])
