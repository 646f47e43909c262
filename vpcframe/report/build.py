"""Making a report: select runs, build the table, write Markdown / CSV / plots, log them.

Files written under the output folder:

* ``report.md``: a header (source, runs, constant settings) and the table;
* ``report.csv``: the same table as numbers (shares in [0, 1], metres, nats);
* ``bars_<metric>.png`` and, when the runs vary K, ``vs_K_<metric>.png`` (:mod:`.plots`).

When the runs come from one sweep (``parent_run_id`` given, or every run has the same parent),
the files are logged to that parent run under ``report/``, and the parent gets Table 1 as its
description and one metric per group and headline metric (:mod:`vpcframe.report.parent`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import List, Optional

import pandas as pd

from vpcframe.report.columns import check_group_keys
from vpcframe.report.markdown import BEST_NOTE, mark_best, markdown_table
from vpcframe.report.parent import log_parent_summary
from vpcframe.report.plots import write_report_plots
from vpcframe.report.runs import (
    ReportError,
    RunSelection,
    default_tracking_uri,
    open_client,
    select_runs,
)
from vpcframe.report.table import (
    TEXT_HEADERS,
    display_groups,
    display_runs,
    grouped_table,
    run_table,
    varying,
)
from vpcframe.tracking.redact import redact_uri

#: Artifact folder of the report inside the parent run.
REPORT_ARTIFACT_DIR = "report"


@dataclass
class ReportOptions:
    """What to report and where.

    Attributes:
        tracking_uri: MLflow tracking URI; ``None`` = :func:`default_tracking_uri`.
        experiment: experiment name (ignored when ``parent_run`` is given).
        parent_run: a sweep's parent run id: report its children only.
        group_by: keys among ``strategy, K, extractor, dataset`` or dotted run params
            (``strategy.n_headings``); empty = one row per run. Params that vary among the
            runs are always added (rows never average runs with different params).
        out_dir: output folder; ``None`` = ``outputs/report/<experiment or parent run id>``.
        plots: write the PNG plots.
        log_to_parent: log the files, Table 1 and the summary metrics to the sweep's parent
            run (when there is one).
    """

    tracking_uri: Optional[str] = None
    experiment: str = "vpcframe"
    parent_run: Optional[str] = None
    group_by: List[str] = field(default_factory=list)
    out_dir: Optional[Path] = None
    plots: bool = True
    log_to_parent: bool = True

    def __post_init__(self) -> None:
        check_group_keys(self.group_by)
        if not self.experiment and not self.parent_run:
            raise ValueError("experiment must be a non-empty name (or give parent_run)")


@dataclass(frozen=True)
class Report:
    """A made report: the runs, the numeric and text tables, the files and where they went."""

    selection: RunSelection
    table: pd.DataFrame
    text: str
    files: list[Path]
    logged_to_run: str | None


def build_report(options: ReportOptions) -> Report:
    """Make the report described by ``options`` (see the module docstring).

    Raises:
        vpcframe.report.runs.ReportError: no database, unknown experiment or run, no finished
            run.
    """
    tracking_uri = options.tracking_uri or default_tracking_uri()
    client = open_client(tracking_uri)
    selection = select_runs(client, options.experiment, options.parent_run)
    runs = selection.runs
    changing = varying(runs, ("extractor", "dataset"))
    constant = [key for key in ("extractor", "dataset") if key not in changing]
    metrics = selection.metrics
    if options.group_by:
        try:
            table = grouped_table(runs, options.group_by, metrics)
        except ValueError as exc:
            raise ReportError(str(exc).replace("group_by", "--group-by", 1)) from None
        shown = display_groups(table.drop(columns=constant, errors="ignore"), metrics)
    else:
        table = run_table(runs, metrics)
        shown = display_runs(table, constant, metrics)
    header = _header(selection, tracking_uri, runs, constant)
    marked = mark_best(shown, table, metrics, grouped=bool(options.group_by))  # #24 hook
    note = [] if marked.equals(shown) else ["", BEST_NOTE]
    text = "\n".join([*header, "", markdown_table(marked, TEXT_HEADERS), *note])

    out_dir = Path(options.out_dir or default_out_dir(selection, options.parent_run))
    out_dir.mkdir(parents=True, exist_ok=True)
    files = [out_dir / "report.md", out_dir / "report.csv"]
    files[0].write_text(text + "\n", encoding="utf-8")
    table.to_csv(files[1], index=False)
    if options.plots:
        files += write_report_plots(out_dir, runs, metrics)

    logged_to = None
    if options.log_to_parent and selection.parent_run_id:
        for path in files:
            client.log_artifact(selection.parent_run_id, str(path), REPORT_ARTIFACT_DIR)
        log_parent_summary(client, selection, options.group_by)
        logged_to = selection.parent_run_id
    return Report(selection, table, text, files, logged_to)


def default_out_dir(selection: RunSelection, parent_run: str | None) -> Path:
    """``outputs/report/<parent run id>`` for a sweep, else ``outputs/report/<experiment>``."""
    return Path("outputs") / "report" / (parent_run or _safe(selection.experiment_name))


def _header(
    selection: RunSelection, tracking_uri: str, runs: pd.DataFrame, constant: list[str]
) -> list[str]:
    source = f"experiment `{selection.experiment_name}`"
    if selection.parent_run_id:
        source += f", sweep parent run `{selection.parent_run_id}`"
    lines = [
        "# vpcframe report",
        "",
        f"- source: {source} at `{redact_uri(tracking_uri)}`",  # no credentials in reports
        f"- finished runs: {len(runs)}"
        + (f" ({selection.earlier} from earlier runs, reused by tracking.skip_completed)"
           if selection.earlier else "")
        + "".join(f"; left out: {n} ({reason})" for reason, n in selection.skipped.items()),
    ]
    for key in constant:
        lines.append(f"- {key}: {runs[key].iloc[0]}")
    lines.append(
        "- SR / NSR / shares over the valid test images; NSR = SR weighted by 1/|class|; "
        "loss = mean cross-entropy (nats); loc. = distance from the predicted class's medoid "
        "to the true position"
    )
    return lines


def _safe(name: str) -> str:
    """A folder name for an experiment name (path separators replaced)."""
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in name) or "experiment"
