"""Real sweeps through the ``vpcframe`` script on the tiny world, read back from MLflow:
``experiment=paper_table1`` (4 strategies, joblib with 2 workers, one fresh SQLite store, the
report on the parent run, descriptors extracted once), its rerun with ``skip_completed``, and
``submitit_local``."""

from __future__ import annotations

import re
from pathlib import Path

import pandas as pd
import pytest
from mlflow_checks import assert_all_finished, job_logs, only_sweep, overlapping, sweep_dirs, sweeps
from scale_helpers import TINY, check, run_vpcframe

pytestmark = pytest.mark.slow

PAPER = ["time", "location", "time_appearance", "location_appearance"]
#: paper_table1 on the tiny world with one seed: 4 jobs, two at a time (the preset's joblib).
TABLE1 = ["-m", "experiment=paper_table1", *TINY, "hydra.sweeper.params.seed=0"]


@pytest.fixture(scope="module")
def table1(tmp_path_factory):
    """paper_table1 (one seed) run once into a fresh store and a fresh feature cache."""
    root = tmp_path_factory.mktemp("table1")
    outputs, cache = root / "outputs", root / "cache"
    proc = check(run_vpcframe(TABLE1, outputs, cache))
    return proc, outputs, cache, f"sqlite:///{outputs}/mlflow.db"


def test_paper_table1_runs_four_strategies_and_logs_the_report_to_the_parent(table1, tmp_path):
    proc, outputs, _, uri = table1
    sweep = only_sweep(uri)
    assert_all_finished(sweep, 4)
    assert sorted(r.data.params["strategy.name"] for r in sweep.children) == sorted(PAPER)
    assert {r.data.params["strategy.K"] for r in sweep.children} == {"5"}
    assert all(r.data.params["seed"] == "0" for r in sweep.children)

    client, parent_id = sweep.client, sweep.parent.info.run_id
    logged = {a.path for a in client.list_artifacts(parent_id, "report")}
    assert {"report/report.md", "report/report.csv"} <= logged
    local = Path(client.download_artifacts(parent_id, "report", str(tmp_path)))
    table = pd.read_csv(local / "report.csv")
    assert sorted(table["strategy"]) == sorted(PAPER)  # one row per strategy
    text = (local / "report.md").read_text()
    assert parent_id in text and all(s in text for s in PAPER)
    by_strategy = {r.data.params["strategy.name"]: r.data.metrics for r in sweep.children}
    for _, row in table.iterrows():  # the report's numbers are the runs' numbers (one seed)
        assert row["n_runs"] == 1
        assert row["sr_top5_mean"] == pytest.approx(by_strategy[row["strategy"]]["test/sr_top5"])
    (sweep_dir,) = sweep_dirs(outputs)
    assert (sweep_dir / "report" / "report.md").read_text() == text


def test_joblib_two_workers_share_one_fresh_sqlite_store(table1):
    proc, outputs, _, uri = table1
    sweep = only_sweep(uri)
    assert_all_finished(sweep, 4)  # no run lost or left RUNNING
    assert overlapping(sweep.children), "the two joblib workers never ran at the same time"
    logs = [path.read_text() for path in job_logs(outputs)]
    assert len(logs) == 4
    for text in [proc.stdout, proc.stderr, *logs]:
        assert "database is locked" not in text and "Traceback" not in text


def test_descriptors_are_extracted_once_for_the_whole_sweep(table1):
    _, outputs, cache, _ = table1
    logs = {path.parent.name: path.read_text() for path in job_logs(outputs)}
    computed = [job for job, text in logs.items() if re.search(r"computing colorhist features of", text)]
    reused = [job for job, text in logs.items() if "features of 2012-03-31 read from cache" in text]
    assert len(computed) == 1, computed  # one extraction of the training session ...
    assert len(reused) == 1 and reused != computed  # ... read back by the other appearance job
    none = [job for job, text in logs.items() if "needs no appearance features" in text]
    assert len(none) == 2  # time and location
    assert len(list((cache / "features").glob("*.npy"))) == 1


def test_skip_completed_rerun_skips_every_job_and_returns_their_metrics(table1):
    _, outputs, cache, uri = table1
    first = only_sweep(uri)
    before = {r.info.run_id: r.data.metrics["test/sr_top5"] for r in first.children}
    proc = check(run_vpcframe(TABLE1, outputs, cache, timeout=900))
    first_again, second = sweeps(uri)
    assert first_again.parent.info.run_id == first.parent.info.run_id
    assert second.children == [] and second.parent.info.status == "FINISHED"
    logs = [p.read_text() for p in job_logs(outputs) if p.is_relative_to(sweep_dirs(outputs)[-1])]
    assert len(logs) == 4
    reused = {}
    for text in logs:
        skipped = re.search(r"already has the FINISHED run (\w+) ", text)
        value = re.search(r"objective test/sr_top5 = (\S+) \(returned to the sweeper\)", text)
        assert skipped and value, text[-2000:]
        assert "fine-tune" not in text  # nothing ran
        reused[skipped.group(1)] = float(value.group(1))
    assert reused.keys() == before.keys()
    for run_id, value in reused.items():
        assert value == pytest.approx(before[run_id], rel=1e-7)
    # the resumed sweep's report is whole (#21): every job, all four from the earlier runs
    assert "finished runs: 4 (4 from earlier runs, reused by tracking.skip_completed)" in \
        proc.stdout + proc.stderr
    parent = second.client.get_run(second.parent.info.run_id)
    assert {f"{s}/test/sr_top5_n" for s in PAPER} <= set(parent.data.metrics)
    assert all(s in parent.data.tags["mlflow.note.content"] for s in PAPER)


def test_submitit_local_runs_two_jobs(tmp_path, shared_cache):
    outputs = tmp_path / "outputs"
    check(run_vpcframe(["-m", *TINY, "strategy=time,location", "hydra/launcher=submitit_local",
                        "hydra.launcher.timeout_min=30"], outputs, shared_cache))
    sweep = only_sweep(f"sqlite:///{outputs}/mlflow.db")
    assert_all_finished(sweep, 2)
    assert sorted(r.data.params["strategy.name"] for r in sweep.children) == ["location", "time"]
    (sweep_dir,) = sweep_dirs(outputs)
    assert list((sweep_dir / ".submitit").iterdir()), "submitit wrote no job folder"
