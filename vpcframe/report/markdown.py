"""Plain Markdown tables (no extra dependency), aligned so they read well in a terminal too."""

from __future__ import annotations

import pandas as pd


def markdown_table(table: pd.DataFrame) -> str:
    """A GitHub-flavoured Markdown table of ``table`` (cells as ``str``), columns padded to
    equal width; the first column left-aligned, the others right-aligned."""
    headers = [str(h) for h in table.columns]
    cells = [[str(v) for v in row] for row in table.itertuples(index=False, name=None)]
    widths = [max([len(h)] + [len(row[i]) for row in cells]) for i, h in enumerate(headers)]

    def line(values: list[str]) -> str:
        padded = [
            v.ljust(w) if i == 0 else v.rjust(w) for i, (v, w) in enumerate(zip(values, widths))
        ]
        return "| " + " | ".join(padded) + " |"

    rule = ["-" * w if i == 0 else "-" * (w - 1) + ":" for i, w in enumerate(widths)]
    return "\n".join([line(headers), "| " + " | ".join(rule) + " |", *map(line, cells)])
