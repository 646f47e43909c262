"""Sweeps on real services, read back from MLflow: a one-node SLURM cluster through
``hydra/launcher=slurm_cpu`` (the submitit_slurm launcher preset), and ``mlflow server`` on
PostgreSQL. The fixtures (conftest.py) install and start the services and stop them by PID."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pandas as pd
import pytest
import yaml
from mlflow_checks import assert_all_finished, only_sweep, sweep_dirs
from scale_helpers import TINY, check, run_vpcframe

from vpcframe.tracking import names


@pytest.mark.slow
@pytest.mark.slurm
def test_two_job_sweep_on_a_real_slurm_cluster(slurm_cluster, tmp_path, shared_cache):
    outputs = tmp_path / "outputs"
    args = ["-m", *TINY, "strategy=time,location", "hydra/launcher=slurm_cpu",
            f"hydra.launcher.partition={slurm_cluster.partition}", "hydra.launcher.cpus_per_task=1",
            "hydra.launcher.mem_gb=1", "hydra.launcher.timeout_min=30", "trainer.num_threads=1"]
    proc = check(run_vpcframe(args, outputs, shared_cache, env=slurm_cluster.env))
    sweep = only_sweep(f"sqlite:///{outputs}/mlflow.db")
    assert_all_finished(sweep, 2)
    assert sorted(r.data.params["strategy.name"] for r in sweep.children) == ["location", "time"]
    # the jobs ran as SLURM jobs: submitit's per-job logs are named by SLURM job id and hold
    # the job's own log lines (its MLflow run id)
    (sweep_dir,) = sweep_dirs(outputs)
    outs = sorted((sweep_dir / ".submitit").rglob("*_log.out"))
    assert len(outs) == 2, proc.stdout[-3000:]
    text = "".join(path.read_text() for path in outs)
    for run in sweep.children:
        assert run.info.run_id in text
    ids = {path.name.split("_")[0] for path in outs}
    shown = subprocess.run(["scontrol", "show", "job", next(iter(ids))], capture_output=True,
                           text=True, env=slurm_cluster.env, timeout=30)
    assert shown.returncode == 0 and f"Partition={slurm_cluster.partition}" in shown.stdout


@pytest.mark.slow
@pytest.mark.postgres
def test_sweep_logged_to_an_mlflow_server_on_postgresql(mlflow_server, tmp_path, shared_cache):
    outputs = tmp_path / "outputs"
    check(run_vpcframe(["-m", *TINY, "strategy=time,location", "tracking.experiment=pg-sweep"],
                       outputs, shared_cache, tracking_uri=mlflow_server.uri))
    assert not (outputs / "mlflow.db").exists()  # everything went to the server
    sweep = only_sweep(mlflow_server.uri, "pg-sweep")
    assert_all_finished(sweep, 2)
    client, parent = sweep.client, sweep.parent
    assert parent.data.tags[names.SWEEP_PARENT_TAG] == "true"
    for run in sweep.children:
        assert run.data.tags[names.PARENT_RUN_TAG] == parent.info.run_id
        params, metrics = run.data.params, run.data.metrics
        assert params["strategy.K"] == "5" and params["extractor.name"] == "colorhist"
        assert 0 <= metrics["test/sr_top1"] <= metrics["test/sr_top5"] <= 1
        assert metrics["partition/n_classes"] >= 1
        assert any(k.startswith("train/") for k in metrics)
        history = client.get_metric_history(run.info.run_id, "train/loss_epoch")
        assert len(history) == 1
        # artifacts went through the server into its artifact root and come back
        assert run.info.artifact_uri.startswith("mlflow-artifacts:")
        local = Path(client.download_artifacts(run.info.run_id, "", str(tmp_path / run.info.run_id)))
        config = yaml.safe_load((local / names.CONFIG_ARTIFACT).read_text())
        assert config["strategy"]["name"] == params["strategy.name"]
        assert config["tracking"]["uri"] == mlflow_server.uri
        table = pd.read_csv(local / names.PARTITION_ARTIFACT)
        assert len(table) == int(run.data.tags["data/train_images"])  # a tag (#21)
        stored = list((mlflow_server.folder / "artifacts").rglob(names.PARTITION_ARTIFACT))
        assert any(run.info.run_id in str(path) for path in stored)


@pytest.mark.slow
@pytest.mark.postgres
def test_the_server_is_started_in_its_own_process_group(mlflow_server):
    """The fixture stops the server and whatever it spawned as one process group."""
    pgid = os.getpgid(mlflow_server.process.pid)
    assert pgid == mlflow_server.process.pid != os.getpgid(0)
