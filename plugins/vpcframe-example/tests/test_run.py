"""The example plugins in a real (tiny) sweep through the installed ``vpcframe`` script, then
``vpcframe-report``: run names and rows tell the two n_headings apart, the rank metric shows."""

from __future__ import annotations

import os
import subprocess

import pytest
from mlflow.tracking import MlflowClient

from vpcframe.testing import console_script


@pytest.mark.slow
def test_sweep_of_the_example_strategy_then_report(tmp_path):
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    env = {**os.environ, "MLFLOW_TRACKING_URI": uri, "MPLBACKEND": "Agg"}
    command = [console_script("vpcframe"), "-m", "dataset.preset=tiny", "trainer.max_epochs=1",
               "strategy=course_sectors", "strategy.K=6", "strategy.n_headings=1,2",
               "extractor=gray_tiles", "metrics=[sr,rank]", "plots.enabled=false",
               "trainer.enable_progress_bar=false", f"paths.outputs={tmp_path}"]
    done = subprocess.run(command, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=1500)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-5000:]

    client = MlflowClient(uri)
    experiment = client.get_experiment_by_name("vpcframe")
    runs = [r for r in client.search_runs([experiment.experiment_id])
            if r.data.params.get("strategy.name") == "course_sectors"]
    assert sorted(r.info.run_name for r in runs) == ["course_sectors K=6 n_headings=1 seed=0",
                                                      "course_sectors K=6 n_headings=2 seed=0"]
    assert all("test/rank_median" in r.data.metrics for r in runs)

    out = tmp_path / "report"
    report = subprocess.run([console_script("vpcframe-report"), "--tracking-uri", uri,
                             "--group-by", "strategy", "--out", str(out), "--no-plots"],
                            capture_output=True, text=True, env=env, timeout=600)
    assert report.returncode == 0, report.stderr
    text = (out / "report.md").read_text()
    header = next(line for line in text.splitlines() if line.startswith("| strategy") or
                  line.startswith("| Strategy"))
    assert "median rank" in header and "rank ≤ 3" in header and "strategy.n_headings" in header
    rows = [line for line in text.splitlines() if "course_sectors" in line]
    assert len(rows) == 2  # n_headings 1 and 2 are never averaged together
