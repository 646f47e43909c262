"""The pyfunc model, per-query predictions and failure gallery of a finished tiny-world run
(tests/serving/conftest.py), read back from the real MLflow store."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import mlflow.pyfunc
import numpy as np
import pandas as pd
import pytest
from mlflow.tracking import MlflowClient

from vpcframe.metrics.ranking import top_classes
from vpcframe.serving.topk import top_class_matrix

from .conftest import REGISTERED

pytestmark = pytest.mark.slow

#: Loads the model in a process where Hydra and OmegaConf cannot be imported, predicts the
#: images of argv[3] and saves logits and the top-5 table.
NO_HYDRA_SCRIPT = """
import sys
sys.modules["hydra"] = None
sys.modules["omegaconf"] = None
import numpy as np, mlflow, mlflow.pyfunc
mlflow.set_tracking_uri(sys.argv[1])
model = mlflow.pyfunc.load_model(sys.argv[2])
images = np.load(sys.argv[3])
np.save(sys.argv[4], model.unwrap_python_model().logits(images))
model.predict(images, params={"top_k": 5}).to_csv(sys.argv[5], index=False)
"""


def test_model_in_a_fresh_process_without_hydra_reproduces_logits_and_sr5(tiny_run, tmp_path):
    images = tmp_path / "images.npy"
    np.save(images, tiny_run.test_images)
    logits, table = tmp_path / "logits.npy", tmp_path / "top5.csv"
    proc = subprocess.run([sys.executable, "-c", NO_HYDRA_SCRIPT, tiny_run.uri,
                           f"runs:/{tiny_run.run_id}/model", str(images), str(logits), str(table)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-4000:]
    got = np.load(logits)
    assert got.shape == tiny_run.test_logits.shape
    assert np.max(np.abs(got - tiny_run.test_logits)) <= 1e-4
    predictions = pd.read_csv(tiny_run.job_dir / "predictions.csv")
    top5 = top_class_matrix(pd.read_csv(table))
    valid = predictions["valid"].to_numpy()
    truth = predictions["true_class"].to_numpy()
    sr5 = float(np.mean((top5[valid] == truth[valid, None]).any(axis=1)))
    assert sr5 == tiny_run.metrics["test/sr_top5"]


def test_model_folder_holds_signature_example_class_table_and_versions(tiny_run):
    local = Path(mlflow.artifacts.download_artifacts(f"runs:/{tiny_run.run_id}/model",
                                                     tracking_uri=tiny_run.uri))
    info = mlflow.models.get_model_info(str(local))
    assert info.signature.inputs.to_dict() == [
        {"type": "tensor", "tensor-spec": {"dtype": "uint8", "shape": (-1, -1, -1, 3)}}]
    assert {"class_1", "score_5", "x", "y"} <= set(info.signature.outputs.input_names())
    assert info.signature.params.to_dict()[0]["name"] == "top_k"
    assert (local / "input_example.json").is_file()
    meta = json.loads((local / "artifacts" / "model.json").read_text())
    assert meta["image_size"] == 64 and meta["run_id"] == tiny_run.run_id
    assert meta["versions"]["extractor.colorhist"].startswith("vpcframe==")
    assert "strategy.location" in meta["versions"] and "metric.sr" in meta["versions"]
    classes = pd.read_csv(local / "artifacts" / "classes.csv")
    partition = pd.read_csv(tiny_run.job_dir / "partition.csv")
    sizes = partition["label"].value_counts().sort_index()
    assert classes["n_images"].tolist() == sizes.reindex(classes["class"], fill_value=0).tolist()
    first = partition[partition["label"] == 0]
    assert classes.loc[0, "centroid_x"] == pytest.approx(first["x"].mean())
    medoid = partition.iloc[int(classes.loc[0, "medoid_index"])]
    assert medoid["label"] == 0 and medoid["utime"] == classes.loc[0, "medoid_utime"]
    # the job folder holds the same model (vpcframe-predict --model <job folder>)
    assert (tiny_run.job_dir / "model" / "MLmodel").is_file()
    # writing it copies three local files: no "Downloading artifacts" bars in the job's output
    assert "Downloading artifacts" not in tiny_run.stderr


def test_model_writer_silences_copy_bars_only_where_the_user_left_them_unset(monkeypatch):
    from mlflow.environment_variables import MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR

    from vpcframe.serving.pyfunc import PROGRESS_BAR_ENV, _no_copy_progress_bars

    monkeypatch.delenv(PROGRESS_BAR_ENV, raising=False)
    with _no_copy_progress_bars():
        assert MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR.get() is False
    assert PROGRESS_BAR_ENV not in os.environ
    monkeypatch.setenv(PROGRESS_BAR_ENV, "true")
    with _no_copy_progress_bars():
        assert MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR.get() is True
    assert os.environ[PROGRESS_BAR_ENV] == "true"


def test_registered_model_version_predicts_like_the_run(tiny_run):
    client = MlflowClient(tiny_run.uri)
    (version,) = client.search_model_versions(f"name='{REGISTERED}'")
    assert version.run_id == tiny_run.run_id and str(version.version) == "1"
    mlflow.set_tracking_uri(tiny_run.uri)
    try:
        model = mlflow.pyfunc.load_model(f"models:/{REGISTERED}/1")
    finally:
        mlflow.set_tracking_uri(None)
    table = model.predict(tiny_run.test_images[:20], params={"top_k": 3})
    assert (top_class_matrix(table) == top_classes(tiny_run.test_logits[:20], 3)).all()


def test_predictions_csv_matches_the_runs_logits_and_localization_metrics(tiny_run):
    rows = pd.read_csv(tiny_run.job_dir / "predictions.csv")
    assert len(rows) == len(tiny_run.test_logits)
    assert (top_class_matrix(rows) == top_classes(tiny_run.test_logits, 5)).all()
    valid = rows["valid"].to_numpy()
    assert int(valid.sum()) == tiny_run.metrics["test/n_valid"]
    assert (rows.loc[~valid, "true_class"] == -1).all()
    errors = rows.loc[valid, "loc_error_m"]
    assert np.median(errors) == pytest.approx(tiny_run.metrics["test/loc_median_m"], rel=1e-9)
    assert np.median(rows.loc[valid, "loc_error_top5_m"]) == pytest.approx(
        tiny_run.metrics["test/loc_top5_median_m"], rel=1e-9)
    assert (rows["score_1"] >= rows["score_2"]).all() and rows["score_1"].le(1).all()
    client = MlflowClient(tiny_run.uri)
    logged = {a.path for a in client.list_artifacts(tiny_run.run_id)}
    assert {"predictions.csv", "test_logits.npy", "model"} <= logged
    plots = {a.path for a in client.list_artifacts(tiny_run.run_id, "plots")}
    assert "plots/failure_gallery.png" in plots
