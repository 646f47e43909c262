"""Lightning's MLFlowLogger calls ``mlflow.set_tracking_uri``, which in MLflow 3 also sets
``$MLFLOW_TRACKING_URI`` for the whole process; the project's logger undoes that, so a second run
composed in the same process (a notebook, a test) gets its own store, not the first run's."""

from __future__ import annotations

import os

import pytest
from mlflow.tracking import MlflowClient

from vpcframe.training.logger import SharedRunMLFlowLogger


def _run_in(store) -> tuple[str, str]:
    uri = f"sqlite:///{store}"
    client = MlflowClient(uri)
    exp = client.create_experiment("e")
    return uri, client.create_run(exp).info.run_id


@pytest.mark.parametrize("before", [None, "sqlite:////somewhere/else.db"])
def test_the_logger_leaves_the_tracking_variable_as_it_found_it(tmp_path, monkeypatch, before):
    if before is None:
        monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    else:
        monkeypatch.setenv("MLFLOW_TRACKING_URI", before)
    uri, run_id = _run_in(tmp_path / "first.db")
    logger = SharedRunMLFlowLogger(uri, run_id)
    logger.log_metrics({"train/loss": 1.0, "epoch": 0}, step=0)  # goes through .experiment
    assert os.environ.get("MLFLOW_TRACKING_URI") == before
    history = MlflowClient(uri).get_metric_history(run_id, "train/loss")
    assert [m.value for m in history] == [1.0]
    assert MlflowClient(uri).get_metric_history(run_id, "epoch") == []  # #21: dropped
