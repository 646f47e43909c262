"""MLflow helpers: params flattening, run names, job runs in a real SQLite store."""

from __future__ import annotations

import os
import signal
import time

import numpy as np
import pytest
from mlflow.tracking import MlflowClient

from vpcframe.pipeline import format_metrics
from vpcframe.plugins.contracts import check_labels
from vpcframe.stages.evaluate import score
from vpcframe.stages.partition import partition_table
from vpcframe.tracking import names
from vpcframe.tracking.mlflow_run import (
    ARTIFACTS_DIRNAME,
    default_artifact_location,
    start_job_run,
)
from vpcframe.tracking.params import MAX_PARAM_LENGTH, default_run_name, flatten_config
from vpcframe.tracking.store import ensure_experiment


def test_flatten_config_dotted_keys():
    flat = flatten_config({"strategy": {"name": "time", "K": 5}, "seed": 0,
                           "metrics": {"sr": {"topk": [1, 5]}}, "x": None, "long": "a" * 7000})
    assert flat["strategy.name"] == "time" and flat["strategy.K"] == "5" and flat["seed"] == "0"
    assert flat["metrics.sr.topk"] == "[1, 5]" and flat["x"] == "None"
    assert len(flat["long"]) == MAX_PARAM_LENGTH and flat["long"].endswith("...")


def test_default_run_name_is_readable():
    assert default_run_name({"strategy": {"name": "location", "K": 100}, "seed": 0}) \
        == "location K=100 seed=0"
    assert default_run_name({"strategy": {"name": "grid_heading", "M": 10}, "seed": 2}) \
        == "grid_heading seed=2"


def test_job_run_in_sqlite_store(tmp_path):
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    run = start_job_run(uri, "exp-a", "time K=3 seed=0", tags={"custom": "1"})
    params = {f"p{i}": str(i) for i in range(250)}  # more than one log_batch request
    run.log_params(params)
    run.log_metrics({"test/sr_top1": 0.25})
    run.end("FINISHED")
    client = MlflowClient(uri)
    got = client.get_run(run.run_id)
    assert got.info.status == "FINISHED" and got.info.run_name == "time K=3 seed=0"
    assert got.data.params == params
    assert got.data.metrics == {"test/sr_top1": 0.25}
    assert got.data.tags["custom"] == "1" and names.VERSION_TAG in got.data.tags
    experiment = client.get_experiment(run.experiment_id)
    assert experiment.tags[names.EXPERIMENT_KIND_TAG] == names.EXPERIMENT_KIND
    assert ensure_experiment(client, "exp-a") == run.experiment_id


def test_default_artifact_location_sits_beside_a_sqlite_store(tmp_path, monkeypatch):
    expected = (tmp_path / "store" / ARTIFACTS_DIRNAME / "vpcframe").as_uri()
    assert default_artifact_location(f"sqlite:///{tmp_path}/store/mlflow.db",
                                      "vpcframe") == expected
    monkeypatch.chdir(tmp_path)
    assert default_artifact_location("sqlite:///store/mlflow.db", "vpcframe") == expected
    odd = default_artifact_location("sqlite:///store/mlflow.db", "../my runs/NCLT 2012")
    assert odd == (tmp_path / "store" / ARTIFACTS_DIRNAME / "_my_runs_NCLT_2012").as_uri()
    for other in ("sqlite://", "sqlite:///:memory:", "http://127.0.0.1:5000",
                  "postgresql://u:p@localhost/mlflow", "databricks"):
        assert default_artifact_location(other, "vpcframe") is None, other


def test_artifacts_follow_the_store_not_the_working_directory(tmp_path, monkeypatch):
    elsewhere = tmp_path / "launched-from"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    uri = f"sqlite:///{tmp_path}/store/mlflow.db"
    run = start_job_run(uri, "exp-art", "time K=3 seed=0")
    note = tmp_path / "note.txt"
    note.write_text("hello")
    run.log_artifact(note, "sub")
    run.end("FINISHED")
    assert (tmp_path / "store" / ARTIFACTS_DIRNAME / "exp-art").is_dir()
    stored = list((tmp_path / "store" / ARTIFACTS_DIRNAME / "exp-art").rglob("note.txt"))
    assert len(stored) == 1 and stored[0].read_text() == "hello"
    assert not (elsewhere / "mlruns").exists() and list(elsewhere.iterdir()) == []
    client = MlflowClient(uri)
    assert client.list_artifacts(run.run_id, "sub")[0].path == "sub/note.txt"


def test_configured_artifact_location_is_used_for_new_experiments_only(tmp_path, monkeypatch,
                                                                       caplog):
    monkeypatch.chdir(tmp_path)
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    run = start_job_run(uri, "exp-conf", "a", artifact_location="my-artifacts")
    run.end("FINISHED")
    client = MlflowClient(uri)
    location = client.get_experiment(run.experiment_id).artifact_location
    assert location == (tmp_path / "my-artifacts").as_uri()
    with caplog.at_level("INFO", logger="vpcframe.tracking"):
        again = start_job_run(uri, "exp-conf", "b", artifact_location="other")
    again.end("FINISHED")
    assert client.get_experiment(again.experiment_id).artifact_location == location
    assert "keeps its artifacts at" in caplog.text and "other" in caplog.text


def test_check_labels_enforces_the_strategy_contract():
    assert check_labels(np.array([0, 0, 1, 2]), 4, "s").dtype == np.int64
    # any integer dtype is accepted and cast; lists too
    got = check_labels(np.array([1, 0, 1], dtype=np.int32), 3, "s")
    assert got.dtype == np.int64 and got.tolist() == [1, 0, 1]
    assert check_labels([0, 1], 2, "s").dtype == np.int64
    assert check_labels(np.zeros(0, dtype=np.int16), 0, "s").shape == (0,)
    with pytest.raises(RuntimeError, match="'my_strategy'.*not contiguous from 0 \\(min 1"):
        check_labels(np.array([1, 1]), 2, "my_strategy")
    with pytest.raises(RuntimeError, match="integers"):
        check_labels(np.array([True, False]), 2, "s")
    with pytest.raises(RuntimeError, match="shape"):
        check_labels(np.array([0, 1]), 3, "s")
    with pytest.raises(RuntimeError, match="not contiguous"):
        check_labels(np.array([0, 2, 2]), 3, "s")
    with pytest.raises(RuntimeError, match="integers"):
        check_labels(np.array([0.0, 1.0]), 2, "s")


def test_partition_table_columns():
    from vpcframe.types import Poses, Session

    poses = Poses(np.array([1, 2], dtype=np.int64), np.array([[0.0, 1.0], [2.0, 3.0]]), np.array([0.1, 0.2]))
    session = Session("s", poses, np.zeros((2, 4, 4, 3), np.uint8), "fp")
    table = partition_table(session, np.array([0, 1]))
    assert list(table.columns) == ["utime", "x", "y", "yaw", "label"]
    assert table.iloc[1].tolist() == [2, 2.0, 3.0, 0.2, 1]


def test_score_prefixes_and_rejects_duplicate_keys():
    class Fixed:
        def __init__(self, values):
            self.values = values

        def compute(self, ctx):
            return self.values

    assert score({"a": Fixed({"x": 1})}, None) == {"test/x": 1.0}
    with pytest.raises(RuntimeError, match="test/x"):
        score({"a": Fixed({"x": 1}), "b": Fixed({"x": 2})}, None)
    assert "test/x" in format_metrics({"test/x": 0.5})


def ended(uri: str, run_id: str) -> tuple[str, bool]:
    info = MlflowClient(uri).get_run(run_id).info
    return info.status, info.end_time is not None and info.end_time >= info.start_time


def test_job_run_context_ends_finished_or_failed(tmp_path):
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    with start_job_run(uri, "ctx", "ok") as run:
        assert ended(uri, run.run_id) == ("RUNNING", False) and run.status is None
    assert ended(uri, run.run_id) == ("FINISHED", True) and run.status == "FINISHED"
    with pytest.raises(ValueError, match="boom"):  # the exception goes on
        with start_job_run(uri, "ctx", "crash") as run:
            raise ValueError("boom")
    assert ended(uri, run.run_id) == ("FAILED", True)
    with start_job_run(uri, "ctx", "judged") as run:  # ended inside the block: kept
        run.end("FAILED")
    assert ended(uri, run.run_id) == ("FAILED", True)


def test_job_run_context_ends_killed_on_interruptions(tmp_path):
    from pytorch_lightning.utilities.exceptions import SIGTERMException

    from vpcframe.cli.signals import JobInterrupted

    uri = f"sqlite:///{tmp_path}/mlflow.db"
    for exc in (JobInterrupted(signal.SIGINT), KeyboardInterrupt(), SIGTERMException()):
        with pytest.raises(type(exc)):
            with start_job_run(uri, "ctx", type(exc).__name__) as run:
                raise exc
        assert ended(uri, run.run_id) == ("KILLED", True), type(exc).__name__


def test_job_run_context_ends_killed_on_a_real_sigterm(tmp_path):
    from vpcframe.cli import signals

    uri = f"sqlite:///{tmp_path}/mlflow.db"
    saved = {s: signal.getsignal(s) for s in signals.HANDLED}
    try:
        assert signals.install()
        with pytest.raises(signals.JobInterrupted) as caught:
            with start_job_run(uri, "ctx", "signalled") as run:
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(5)  # the handler raises before this ends
    finally:
        for signum, handler in saved.items():
            signal.signal(signum, handler)
    assert caught.value.signum == signal.SIGTERM
    assert ended(uri, run.run_id) == ("KILLED", True)


def test_sweep_status_from_its_children():
    from vpcframe.tracking.sweep import sweep_status

    assert sweep_status(False, ["FINISHED", "FINISHED"]) == "FINISHED"
    assert sweep_status(False, []) == "FINISHED"
    assert sweep_status(False, ["FINISHED", "FAILED"]) == "FAILED"
    assert sweep_status(True, ["FINISHED", "FAILED"]) == "FAILED"
    assert sweep_status(True, []) == "FAILED"
    assert sweep_status(True, ["FINISHED", "KILLED"]) == "KILLED"
