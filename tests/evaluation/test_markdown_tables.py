"""report.md renders as Markdown tables (checked with a real parser, markdown-it-py), marks the
best value of each metric column with a direction, orders threshold columns by number, and
``vpcframe-report`` finds the store of ``paths.outputs=...`` as a run does."""

from __future__ import annotations

import pandas as pd
import pytest
from markdown_it import MarkdownIt
from mlflow.entities import Metric, Param
from mlflow.tracking import MlflowClient

from vpcframe.cli.report_cmd import main as report_main
from vpcframe.report.build import ReportOptions, build_report
from vpcframe.report.markdown import BEST_NOTE, markdown_table


def parsed_tables(text: str) -> list[dict]:
    """Every table markdown-it finds in ``text``: {"header": [...], "rows": [[...], ...]}."""
    tokens = MarkdownIt("commonmark").enable("table").parse(text)
    tables, row, section = [], None, None
    for token in tokens:
        if token.type == "table_open":
            tables.append({"header": [], "rows": []})
        elif token.type in ("thead_open", "tbody_open"):
            section = token.type
        elif token.type == "tr_open":
            row = []
        elif token.type == "inline" and tables and row is not None:
            row.append(token.content)
        elif token.type == "tr_close":
            (tables[-1]["header"].extend(row) if section == "thead_open"
             else tables[-1]["rows"].append(row))
            row = None
    return tables


def test_one_character_columns_still_make_a_table():
    text = markdown_table(pd.DataFrame({"a": ["x", "y"], "K": ["1", "2"], "n": ["3", "4"]}))
    assert "| : |" not in text and "| :" not in text
    [table] = parsed_tables(text)
    assert table == {"header": ["a", "K", "n"], "rows": [["x", "1", "3"], ["y", "2", "4"]]}
    assert text.splitlines()[1] == "| --- | --: | --: |"


def test_a_pipe_in_a_cell_does_not_split_it():
    [table] = parsed_tables(markdown_table(pd.DataFrame({"run": ["a|b"], "v": ["1"]})))
    assert table["rows"] == [["a|b", "1"]]


def test_report_renders_and_marks_the_best_values(mlflow_store, tmp_path):
    report = build_report(ReportOptions(tracking_uri=mlflow_store.uri, out_dir=tmp_path, plots=False))
    text = (tmp_path / "report.md").read_text()
    [table] = parsed_tables(text)
    assert len(table["rows"]) == len(report.table) == 3
    assert table["header"][:5] == ["Strategy", "#Class", "top-5 SR", "top-1 NSR", "Loss"]
    column = {h: [row[i] for row in table["rows"]] for i, h in enumerate(table["header"])}
    best_sr = report.table["sr_top5"].idxmax()
    best_loss = report.table["loss"].idxmin()
    assert [c.startswith("**") for c in column["top-5 SR"]] == [i == best_sr for i in range(3)]
    assert [c.startswith("**") for c in column["Loss"]] == [i == best_loss for i in range(3)]
    assert column["top-5 SR"][best_sr] == f"**{100 * report.table['sr_top5'][best_sr]:.1f}%**"
    assert not any(c.startswith("**") for c in column["#Class"])  # a count has no direction
    assert BEST_NOTE in text


def _store_with_thresholds(root):
    uri = f"sqlite:///{root / 'mlflow.db'}"
    client = MlflowClient(uri)
    experiment = client.create_experiment("vpcframe", artifact_location=str(root / "artifacts"))
    for k, share in ((10, 0.3), (20, 0.5)):
        run = client.create_run(experiment, run_name=f"location K={k} seed=0")
        params = {"strategy.name": "location", "strategy.K": str(k), "seed": "0",
                  "metrics.localization.name": "localization"}
        metrics = {"partition/n_classes": k, "test/sr_top5": share, "test/loc_within_25m": share,
                   "test/loc_within_5m": share / 3, "test/loc_within_10m": share / 2}
        client.log_batch(run.info.run_id, params=[Param(a, b) for a, b in params.items()],
                         metrics=[Metric(a, float(b), 0, 0) for a, b in metrics.items()])
        client.set_terminated(run.info.run_id, "FINISHED")
    return uri


def test_threshold_columns_are_ordered_by_number(tmp_path):
    uri = _store_with_thresholds(tmp_path)
    build_report(ReportOptions(tracking_uri=uri, out_dir=tmp_path / "out", plots=False))
    [table] = parsed_tables((tmp_path / "out" / "report.md").read_text())
    within = [h for h in table["header"] if h.startswith("loc. ≤")]
    # 18 m is one of the paper's fixed columns; the extra ones follow, by number (not as text).
    assert within == ["loc. ≤ 18 m", "loc. ≤ 5 m", "loc. ≤ 10 m", "loc. ≤ 25 m"]


def test_report_finds_the_store_of_paths_outputs(tmp_path, monkeypatch, capsys):
    outputs = tmp_path / "runs-here"
    outputs.mkdir()
    _store_with_thresholds(outputs)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    assert report_main(["--no-plots", "--no-log"]) == 2  # nothing under ./outputs here
    assert "no MLflow database" in capsys.readouterr().err
    assert report_main([f"paths.outputs={outputs}", "--no-plots", "--no-log"]) == 0
    text = (outputs / "report" / "vpcframe" / "report.md").read_text()
    assert len(parsed_tables(text)[0]["rows"]) == 2
    monkeypatch.chdir(tmp_path)  # the run's default: ./outputs relative to the folder
    (tmp_path / "outputs").symlink_to(outputs)
    assert report_main(["--no-plots", "--no-log", "--out", str(tmp_path / "r")]) == 0
    with pytest.raises(SystemExit):
        report_main(["strategy.K=3"])  # only the keys that place the store
    assert "expected KEY=VALUE with KEY one of paths.outputs" in capsys.readouterr().err
