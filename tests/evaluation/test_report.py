from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from mlflow.tracking import MlflowClient
from report_checks import assert_real_png, assert_rows_match_runs

from vpcframe.report.build import ReportOptions, build_report
from vpcframe.report.runs import ReportError


def test_parent_run_report_matches_runs_writes_files_and_logs_them(mlflow_store, tmp_path):
    client = MlflowClient(mlflow_store.uri)
    out = tmp_path / "report"
    report = build_report(
        ReportOptions(tracking_uri=mlflow_store.uri, parent_run=mlflow_store.parent_id, out_dir=out)
    )
    table = report.table
    assert sorted(table["run_id"]) == sorted(mlflow_store.child_ids)
    assert table["strategy"].tolist() == ["time", "location"]  # the paper's order
    assert_rows_match_runs(table, client)

    markdown = (out / "report.md").read_text()
    for row in table.itertuples():
        assert f"{100 * row.sr_top5:.1f}%" in markdown
        assert f"{100 * row.nsr_top1:.3f}%" in markdown
        assert f"{row.loss:.2f}" in markdown
        assert f"{row.loc_median_m:.1f} m" in markdown
    header = next(line for line in markdown.splitlines() if line.startswith("| Strategy"))
    assert [cell.strip() for cell in header.split("|")[1:6]] == [
        "Strategy", "#Class", "top-5 SR", "top-1 NSR", "Loss"
    ]
    csv = pd.read_csv(out / "report.csv")
    pd.testing.assert_frame_equal(
        csv[["run_id", "sr_top5", "loss"]], table[["run_id", "sr_top5", "loss"]]
    )

    pngs = [path for path in report.files if path.suffix == ".png"]
    assert {path.name for path in pngs} >= {"bars_sr_top5.png", "bars_loc_median_m.png"}
    assert not any(path.name.startswith("vs_K") for path in pngs)  # K does not vary here
    for path in pngs:
        assert_real_png(path)

    assert report.logged_to_run == mlflow_store.parent_id
    logged = {a.path for a in client.list_artifacts(mlflow_store.parent_id, "report")}
    assert logged == {f"report/{path.name}" for path in report.files}


def test_experiment_report_keeps_finished_runs_only(mlflow_store, tmp_path):
    report = build_report(
        ReportOptions(tracking_uri=mlflow_store.uri, out_dir=tmp_path, plots=False)
    )
    client = MlflowClient(mlflow_store.uri)
    statuses = {client.get_run(run_id).info.status for run_id in report.table["run_id"]}
    assert statuses == {"FINISHED"}
    # the two children and the standalone run; not the sweep parent, FAILED or RUNNING runs
    assert len(report.table) == 3
    assert mlflow_store.parent_id not in set(report.table["run_id"])
    assert report.selection.skipped == {"sweep parent": 1}
    assert report.logged_to_run is None  # the runs do not share one parent
    assert_rows_match_runs(report.table, client)


def test_group_by_strategy_gives_mean_and_std_over_seeds_per_k(mlflow_store, tmp_path):
    client = MlflowClient(mlflow_store.uri)
    report = build_report(
        ReportOptions(tracking_uri=mlflow_store.uri, experiment="seeds", group_by=["strategy"],
                      out_dir=tmp_path)
    )
    table = report.table
    # K varies, so groups are (strategy, K); grid_heading has no K and is its own group.
    assert list(zip(table["strategy"], table["K"].fillna(-1))) == [
        ("time", 10), ("location", 10), ("location", 20), ("grid_heading", -1)
    ]
    assert table["n_runs"].tolist() == [3, 2, 1, 1]
    assert table["seeds"].tolist() == ["0,1,2", "0,1", "0", "0"]
    experiment = client.get_experiment_by_name("seeds")
    runs = client.search_runs([experiment.experiment_id])
    time_sr5 = [
        r.data.metrics["test/sr_top5"] for r in runs if r.data.params["strategy.name"] == "time"
    ]
    assert table.loc[0, "sr_top5_mean"] == pytest.approx(np.mean(time_sr5))
    assert table.loc[0, "sr_top5_std"] == pytest.approx(np.std(time_sr5, ddof=1))
    assert np.isnan(table.loc[2, "sr_top5_std"])

    text = report.text
    mean, std = table.loc[0, "sr_top5_mean"], table.loc[0, "sr_top5_std"]
    assert f"{100 * mean:.1f}% ± {100 * std:.1f}%" in text
    names = {path.name for path in report.files}
    assert {"vs_K_sr_top5.png", "vs_K_loc_median_m.png"} <= names
    assert_real_png(tmp_path / "vs_K_sr_top5.png")
    assert_real_png(tmp_path / "bars_sr_top5.png")


def test_clear_errors(mlflow_store, tmp_path):
    unknown = r"no MLflow experiment named 'nope'; existing experiments: .*'seeds'.*'vpcframe'"
    with pytest.raises(ReportError, match=unknown):
        build_report(ReportOptions(tracking_uri=mlflow_store.uri, experiment="nope"))
    with pytest.raises(ReportError, match=r"no finished runs .*experiment 'empty' \(1 RUNNING\)"):
        build_report(ReportOptions(tracking_uri=mlflow_store.uri, experiment="empty"))
    with pytest.raises(ReportError, match="no MLflow run with id 'deadbeef'"):
        build_report(ReportOptions(tracking_uri=mlflow_store.uri, parent_run="deadbeef"))
    missing = tmp_path / "nothing" / "mlflow.db"
    with pytest.raises(ReportError, match="no MLflow database at"):
        build_report(ReportOptions(tracking_uri=f"sqlite:///{missing}"))
    assert not missing.exists()  # the report must not create an empty database
    with pytest.raises(ValueError, match="group_by must be a list of strategy"):
        ReportOptions(group_by=["seed"])
