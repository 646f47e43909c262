"""End to end: a real two-job sweep through the ``vpcframe`` console script, then the report of
its parent run. Slow (it fine-tunes two tiny classifiers)."""

from __future__ import annotations

import os
import subprocess

import pytest
from mlflow.tracking import MlflowClient
from report_checks import assert_real_png, assert_rows_match_runs

from vpcframe.report.build import ReportOptions, build_report
from vpcframe.testing import console_script
from vpcframe.tracking import names


@pytest.mark.slow
def test_sweep_then_report_by_parent_run(tmp_path):
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    env = {**os.environ, "MLFLOW_TRACKING_URI": uri}
    command = [
        console_script("vpcframe"), "-m", "dataset=synthetic", "dataset.preset=tiny",
        "trainer.max_epochs=1", "strategy=time,location", f"paths.outputs={tmp_path}",
    ]
    done = subprocess.run(command, cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=1200)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-5000:]

    client = MlflowClient(uri)
    experiment = client.get_experiment_by_name("vpcframe")
    parents = client.search_runs(
        [experiment.experiment_id], filter_string=f"tags.`{names.SWEEP_PARENT_TAG}` = 'true'"
    )
    assert len(parents) == 1
    parent_id = parents[0].info.run_id
    children = client.search_runs(
        [experiment.experiment_id], filter_string=f"tags.`{names.PARENT_RUN_TAG}` = '{parent_id}'"
    )
    assert sorted(run.data.params["strategy.name"] for run in children) == ["location", "time"]

    report = build_report(
        ReportOptions(tracking_uri=uri, parent_run=parent_id, out_dir=tmp_path / "report")
    )
    assert sorted(report.table["run_id"]) == sorted(run.info.run_id for run in children)
    assert report.table["strategy"].tolist() == ["time", "location"]
    assert_rows_match_runs(report.table, client)
    for path in report.files:
        if path.suffix == ".png":
            assert_real_png(path)
    logged = {a.path for a in client.list_artifacts(parent_id, "report")}
    assert "report/report.md" in logged and "report/report.csv" in logged
