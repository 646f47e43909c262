"""SLURM preflight (vpcframe/cli/slurm_preflight.py): a request the partition cannot satisfy
fails in one line naming the key, before anything is submitted or logged. The parsing and
comparison without a cluster, then on the real one-node cluster (marker ``slurm``)."""

from __future__ import annotations

import os
import subprocess

import pytest
from omegaconf import OmegaConf
from scale_helpers import TINY, run_vpcframe

from vpcframe.cli.slurm_preflight import Partition, PreflightError, check_request, slurm_minutes

PART = Partition(name="cpu", state="UP", nodes=1, cpus=2, memory_mb=8192, gpus=0,
                 max_time_min=60, max_mem_per_node_mb=None)


@pytest.mark.parametrize("text,minutes", [("INFINITE", None), ("UNLIMITED", None), ("30", 30),
                                          ("2:00:00", 120), ("1-12:00:00", 2160), ("1-2", 1560),
                                          ("10:30", 11)])
def test_slurm_time_formats(text, minutes):
    assert slurm_minutes(text) == minutes


@pytest.mark.parametrize("request_,line", [
    ({"cpus_per_task": 4}, "hydra.launcher.cpus_per_task=4 > 2 CPUs on partition cpu"),
    ({"cpus_per_task": 1, "tasks_per_node": 3},
     "hydra.launcher.cpus_per_task=1 x tasks_per_node=3 > 2 CPUs on partition cpu"),
    ({"mem_gb": 16}, "hydra.launcher.mem_gb=16 > 8.0 GB of memory per node on partition cpu"),
    ({"gpus_per_node": 1}, "hydra.launcher.gpus_per_node=1 > 0 GPUs on partition cpu"),
    ({"timeout_min": 120}, "hydra.launcher.timeout_min=120 > MaxTime 60 min on partition cpu"),
    ({"nodes": 2}, "hydra.launcher.nodes=2 > 1 nodes on partition cpu"),
])
def test_a_request_the_partition_cannot_satisfy_names_the_key(request_, line):
    with pytest.raises(PreflightError) as caught:
        check_request(OmegaConf.create(request_), PART)
    assert str(caught.value) == line


def test_a_request_that_fits_passes():
    check_request(OmegaConf.create({"cpus_per_task": 2, "mem_gb": 8, "timeout_min": 60,
                                    "gpus_per_node": None, "nodes": 1}), PART)


@pytest.mark.slow
@pytest.mark.slurm
@pytest.mark.parametrize("override,expected", [
    ("hydra.launcher.cpus_per_task={big}",
     "hydra.launcher.cpus_per_task={big} > {cpus} CPUs on partition debug"),
    ("hydra.launcher.mem_gb=100000", "hydra.launcher.mem_gb=100000 > "),
    ("hydra.launcher.partition=nosuch", "hydra.launcher.partition=nosuch: no such partition"),
])
def test_an_oversized_slurm_request_fails_in_one_line_before_submission(
        slurm_cluster, tmp_path, shared_cache, override, expected):
    cpus = os.cpu_count() or 1
    fill = {"big": cpus + 2, "cpus": cpus}
    outputs = tmp_path / "outputs"
    args = ["-m", *TINY, "strategy=time,location", "hydra/launcher=slurm_cpu",
            "hydra.launcher.partition=debug", "hydra.launcher.cpus_per_task=1", "hydra.launcher.mem_gb=1",
            override.format(**fill)]
    proc = run_vpcframe(args, outputs, shared_cache, env=slurm_cluster.env, timeout=300)
    assert proc.returncode == 1, proc.stderr[-3000:]
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("vpcframe:")]
    assert len(lines) == 1 and lines[0].startswith("vpcframe: error: " + expected.format(**fill)), \
        proc.stderr[-3000:]
    assert "Traceback" not in proc.stderr
    queued = subprocess.run(["squeue", "-h"], capture_output=True, text=True, env=slurm_cluster.env,
                            timeout=30)
    assert queued.returncode == 0 and queued.stdout.strip() == "", queued.stdout
    assert not (outputs / "multiruns").exists() or not list((outputs / "multiruns").rglob(".submitit"))
    if (outputs / "mlflow.db").exists():  # no parent run was created
        from mlflow.tracking import MlflowClient

        client = MlflowClient(f"sqlite:///{outputs}/mlflow.db")
        exp = client.get_experiment_by_name("vpcframe")
        assert exp is None or not client.search_runs([exp.experiment_id])


@pytest.mark.slow
@pytest.mark.slurm
def test_sigterm_to_the_submitter_cancels_the_array_and_ends_every_run_killed(
        slurm_cluster, tmp_path, shared_cache):
    import signal
    import time

    from mlflow_checks import only_sweep
    from scale_helpers import start_vpcframe

    outputs = tmp_path / "outputs"
    args = ["-m", *TINY, "seed=0,1,2", "hydra/launcher=slurm_cpu",
            "hydra.launcher.partition=debug", "hydra.launcher.cpus_per_task=1", "hydra.launcher.mem_gb=1",
            "hydra.launcher.timeout_min=30", "hydra.launcher.array_parallelism=1",
            "trainer.num_threads=1", "trainer.max_epochs=1000"]
    job = start_vpcframe(args, outputs, shared_cache, env=slurm_cluster.env)
    deadline = time.monotonic() + 600
    while not any("[5/7] fine-tune" in p.read_text(errors="replace")  # the first task is training
                  for p in outputs.glob("multiruns/*/*/.submitit/*/*_log.out")):
        assert job.proc.poll() is None and time.monotonic() < deadline, job.stderr[-3000:]
        time.sleep(0.5)
    job.proc.send_signal(signal.SIGTERM)
    assert job.finish(timeout=180) == 143, job.stderr[-3000:]

    queued = subprocess.run(["squeue", "-h"], capture_output=True, text=True, env=slurm_cluster.env,
                            timeout=30)
    assert queued.stdout.strip() == "", queued.stdout  # nothing left queued or running
    sweep = only_sweep(f"sqlite:///{outputs}/mlflow.db")
    assert sweep.parent.info.status == "KILLED"
    statuses = [r.info.status for r in sweep.children]
    assert statuses and all(s == "KILLED" for s in statuses), statuses  # the started task(s)
    lines = [ln for ln in job.stderr.splitlines() if ln.startswith("vpcframe:")]
    assert len(lines) == 1 and "KILLED" in lines[0] and "never started" in lines[0], job.stderr[-3000:]
