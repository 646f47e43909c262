"""Whole runs through the ``vpcframe`` console script, read back from a real MLflow store."""

from __future__ import annotations

import os
import platform
import re
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from mlflow.tracking import MlflowClient
from PIL import Image

from vpcframe.testing import console_script
from vpcframe.tracking import names

pytestmark = pytest.mark.slow

VPCFRAME = console_script("vpcframe")
SPEC_TEST_METRICS = [
    "test/sr_top1", "test/sr_top5", "test/nsr_top1", "test/nsr_top5", "test/loss",
    "test/n_valid", "test/n_invalid", "test/loc_median_m", "test/loc_within_5m",
    "test/loc_within_10m", "test/loc_within_18m", "test/loc_within_25m",
]


def run_vpcframe(args: list[str], outputs: Path, cache: Path, env_uri: str | None = None,
                 timeout: int = 600) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}
    if env_uri:
        env["MLFLOW_TRACKING_URI"] = env_uri
    cmd = [VPCFRAME, *args, f"paths.outputs={outputs}", f"paths.cache={cache}"]
    return subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=timeout,
                          cwd=outputs.parent)


def printed_metrics(stdout: str) -> dict[str, float]:
    block = stdout.split("results:")[-1]
    return {m.group(1): float(m.group(2))
            for m in re.finditer(r"^\s+(\S+/\S+)\s+(\S+)$", block, flags=re.M)}


def runs_of(uri: str, experiment: str = "vpcframe"):
    client = MlflowClient(uri)
    exp = client.get_experiment_by_name(experiment)
    return client, ([] if exp is None else client.search_runs([exp.experiment_id]))


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory, shared_cache):
    """The spec's smoke run, with the default tracking URI (SQLite under paths.outputs)."""
    outputs = tmp_path_factory.mktemp("smoke") / "outputs"
    args = ["dataset=synthetic", "dataset.preset=tiny", "trainer.max_epochs=1"]
    proc = run_vpcframe(args, outputs, shared_cache)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-5000:]
    overrides = args + [f"paths.outputs={outputs}", f"paths.cache={shared_cache}"]
    return proc, outputs, args, overrides


def test_smoke_run_tracks_params_metrics_tags_and_artifacts(smoke_run):
    proc, outputs, args, overrides = smoke_run
    uri = f"sqlite:///{outputs}/mlflow.db"
    client, runs = runs_of(uri)
    assert len(runs) == 1
    run = runs[0]
    assert run.info.status == "FINISHED"
    params = run.data.params
    assert params["strategy.name"] == "location"
    assert params["extractor.name"] == "efficientnet_lite0"
    assert params["dataset.name"] == "synthetic" and params["dataset.preset"] == "tiny"
    assert params["seed"] == "0" and params["trainer.max_epochs"] == "1"
    assert run.info.run_name == f"location K={params['strategy.K']} seed=0"

    metrics = run.data.metrics
    for key in SPEC_TEST_METRICS + ["partition/n_classes", "partition/place_purity"]:
        assert key in metrics, key
    assert 0 <= metrics["partition/place_purity"] <= 1
    if platform.system() == "Linux" and platform.libc_ver()[0] == "glibc":
        # the job's process keeps freed buffers mapped (trainer.allocator=auto)
        assert "trainer.allocator=auto: glibc keeps freed buffers mapped" in proc.stdout
    printed = printed_metrics(proc.stdout)
    assert set(SPEC_TEST_METRICS) <= set(printed)
    for key, value in printed.items():
        assert metrics[key] == pytest.approx(value, rel=1e-5, abs=1e-9), key
    assert 0 <= metrics["test/sr_top1"] <= metrics["test/sr_top5"] <= 1
    tags = run.data.tags
    # the data's constants are tags (#21), the same numbers as the metrics count
    assert metrics["test/n_valid"] + metrics["test/n_invalid"] == int(tags["data/test_images"])
    assert not any(k.startswith(("data/", "system/")) or k == "epoch" for k in metrics)
    assert "system/train_n_decoded" in tags and "paths.outputs" not in params
    assert tags["vpcframe.strategy"] == "location" and tags["vpcframe.seed"] == "0"
    assert any(k.startswith("train/") for k in metrics) and any(k.startswith("val/") for k in metrics)
    history = client.get_metric_history(run.info.run_id, "train/loss_epoch")
    assert len(history) == 1  # one epoch

    assert tags[names.VERSION_TAG]
    assert tags[names.OVERRIDES_TAG] == " ".join(overrides)

    # artifacts live beside the SQLite store under paths.outputs, not in ./mlruns of the
    # folder the command ran from
    assert run.info.artifact_uri.startswith((outputs / "mlartifacts" / "vpcframe").as_uri() + "/")
    assert not (outputs.parent / "mlruns").exists()
    local = Path(client.download_artifacts(run.info.run_id, "", str(outputs.parent / "dl")))
    config = yaml.safe_load((local / names.CONFIG_ARTIFACT).read_text())
    assert config["strategy"]["name"] == "location" and config["dataset"]["preset"] == "tiny"
    assert config["tracking"]["uri"] == uri  # resolved, not an interpolation
    table = pd.read_csv(local / names.PARTITION_ARTIFACT)
    assert list(table.columns) == ["utime", "x", "y", "yaw", "label"]
    assert len(table) == int(tags["data/train_images"])
    assert table["label"].nunique() == metrics["partition/n_classes"]
    png = local / names.PARTITION_MAP_ARTIFACT
    with Image.open(png) as image:
        assert image.size[0] > 200 and len(np.unique(np.asarray(image.convert("L")))) > 10
    assert (local / names.PER_CLASS_ARTIFACT).exists()

    job_dir = Path(tags["vpcframe.output_dir"])
    assert job_dir.is_relative_to(outputs)
    assert list((job_dir / "checkpoints").glob("*.ckpt"))
    assert (job_dir / names.PARTITION_ARTIFACT).exists()


def test_env_tracking_uri_wins_over_the_default(smoke_run, tmp_path, shared_cache):
    _, outputs, args, _ = smoke_run
    env_uri = f"sqlite:///{tmp_path}/env.db"
    proc = run_vpcframe(args + ["strategy=time", "extractor=colorhist"], outputs, shared_cache,
                        env_uri=env_uri)
    assert proc.returncode == 0, proc.stderr[-5000:]
    _, env_runs = runs_of(env_uri)
    assert [r.data.params["strategy.name"] for r in env_runs] == ["time"]
    _, default_runs = runs_of(f"sqlite:///{outputs}/mlflow.db")
    assert len(default_runs) == 1  # the env URI won over the default


def test_failing_job_ends_its_run_failed_with_the_error(tmp_path, shared_cache):
    outputs = tmp_path / "outputs"
    proc = run_vpcframe(["dataset.preset=tiny", "extractor=colorhist", "gt.max_distance_m=0.001"],
                        outputs, shared_cache)
    assert proc.returncode != 0
    assert "no test image has a valid ground truth" in proc.stderr
    client, runs = runs_of(f"sqlite:///{outputs}/mlflow.db")
    assert len(runs) == 1 and runs[0].info.status == "FAILED"
    local = Path(client.download_artifacts(runs[0].info.run_id, "error.txt", str(tmp_path)))
    assert "no test image has a valid ground truth" in local.read_text()


def test_bad_parameter_fails_before_any_run_is_created(tmp_path, shared_cache):
    outputs = tmp_path / "outputs"
    proc = run_vpcframe(["dataset.preset=tiny", "strategy.K=0"], outputs, shared_cache, timeout=120)
    assert proc.returncode != 0
    assert "strategy.K" in proc.stderr
    _, runs = runs_of(f"sqlite:///{outputs}/mlflow.db")
    assert runs == []


def test_multirun_with_joblib_makes_a_parent_and_finished_children(tmp_path, shared_cache):
    outputs = tmp_path / "outputs"
    proc = run_vpcframe(["-m", "dataset.preset=tiny", "extractor=colorhist", "trainer.max_epochs=1",
                         "strategy=time,location", "hydra/launcher=joblib",
                         "hydra.launcher.n_jobs=2"], outputs, shared_cache)
    assert proc.returncode == 0, proc.stderr[-5000:]
    _, runs = runs_of(f"sqlite:///{outputs}/mlflow.db")
    parents = [r for r in runs if r.data.tags.get(names.SWEEP_PARENT_TAG) == "true"]
    assert len(parents) == 1
    parent = parents[0]
    children = [r for r in runs if r.data.tags.get(names.PARENT_RUN_TAG) == parent.info.run_id]
    assert sorted(r.data.params["strategy.name"] for r in children) == ["location", "time"]
    assert all(r.info.status == "FINISHED" for r in children)
    assert parent.info.status == "FINISHED"
    assert len(runs) == 3


def test_ddp_on_two_cpu_processes_gives_one_finished_run(tmp_path, shared_cache):
    outputs = tmp_path / "outputs"
    proc = run_vpcframe(["dataset.preset=tiny", "extractor=colorhist", "trainer=ddp_cpu",
                         "trainer.max_epochs=1"], outputs, shared_cache)
    assert proc.returncode == 0, proc.stderr[-5000:]
    _, runs = runs_of(f"sqlite:///{outputs}/mlflow.db")
    assert len(runs) == 1 and runs[0].info.status == "FINISHED"
    assert any(k.startswith("train/") for k in runs[0].data.metrics)
    assert "test/sr_top5" in runs[0].data.metrics
