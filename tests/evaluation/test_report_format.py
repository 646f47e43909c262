from __future__ import annotations

import math

import pandas as pd

from vpcframe.report.columns import (
    METRIC_BY_KEY,
    format_mean_std,
    format_value,
    percent,
    strategy_sort_key,
)
from vpcframe.report.markdown import markdown_table


def test_values_are_written_like_the_paper():
    assert percent(1)(0.316) == "31.6%"
    assert format_value(METRIC_BY_KEY["nsr_top1"], 0.00938) == "0.938%"
    assert format_value(METRIC_BY_KEY["loss"], 3.971) == "3.97"
    assert format_value(METRIC_BY_KEY["n_classes"], 728.0) == "728"
    assert format_value(METRIC_BY_KEY["n_classes"], 9.5) == "9.5"
    assert format_value(METRIC_BY_KEY["loc_median_m"], 12.345) == "12.3 m"
    assert format_value(METRIC_BY_KEY["sr_top5"], math.nan) == "–"
    assert format_mean_std(METRIC_BY_KEY["sr_top5"], 0.316, 0.012) == "31.6% ± 1.2%"
    assert format_mean_std(METRIC_BY_KEY["sr_top5"], 0.316, math.nan) == "31.6%"


def test_paper_strategies_sort_first_in_paper_order():
    names = ["grid_heading", "location_appearance", "time", "adaptive_cells", "location",
             "time_appearance"]
    assert sorted(names, key=strategy_sort_key) == [
        "time", "location", "time_appearance", "location_appearance", "adaptive_cells",
        "grid_heading",
    ]


def test_markdown_table_pads_and_aligns():
    table = pd.DataFrame({"Strategy": ["time", "location"], "SR": ["1.0%", "31.6%"],
                          "run": ["a", "bb"]})
    lines = markdown_table(table, left=["run"]).splitlines()
    assert lines == [
        "| Strategy |    SR | run |",
        "| -------- | ----: | --- |",
        "| time     |  1.0% | a   |",
        "| location | 31.6% | bb  |",
    ]
