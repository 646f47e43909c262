"""SLURM preflight (vpcframe/cli/slurm_preflight.py): a request the partition cannot satisfy
fails in one line naming the key, before anything is submitted or logged. The parsing and
comparison without a cluster, then on the real one-node cluster (marker ``slurm``)."""

from __future__ import annotations

import os
import subprocess

import pytest
from omegaconf import OmegaConf
from scale_helpers import TINY, check, run_vpcframe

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
    ({"cpus_per_task": 1, "tasks_per_node": 2},
     "hydra.launcher.tasks_per_node=2: each task would run the whole job, with its own MLflow run; "
     "use 1 task per job and let trainer.strategy=ddp_spawn start the ranks (trainer=ddp)"),
])
def test_a_request_the_partition_cannot_satisfy_names_the_key(request_, line):
    with pytest.raises(PreflightError) as caught:
        check_request(OmegaConf.create(request_), PART)
    assert str(caught.value) == line


@pytest.mark.parametrize("reason,nodes,stuck", [
    ("PartitionTimeLimit", [], True), ("PartitionConfig", ["idle"], True),
    ("BadConstraints", ["idle"], True), ("QOSMaxCpuPerJobLimit", [], True),
    ("ReqNodeNotAvail, UnavailableNodes:n1", ["drained", "down*"], True),
    ("ReqNodeNotAvail, UnavailableNodes:n1", ["drained", "idle"], False),
    ("Nodes required for job are DOWN, DRAINED or reserved for jobs in higher priority "
     "partitions", ["drained"], True),
    ("Nodes required for job are DOWN, DRAINED or reserved for jobs in higher priority "
     "partitions", ["drained", "allocated"], False),
    ("Resources", ["mixed"], False), ("Priority", [], False), ("JobHeldUser", [], False),
    ("BeginTime", [], False), ("QOSMaxJobsPerUserLimit", [], False)])
def test_which_pending_reasons_cannot_clear(reason, nodes, stuck):
    from vpcframe.cli.slurm_pending import cannot_clear

    assert cannot_clear(reason, nodes) is stuck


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
    ("hydra.launcher.tasks_per_node=2", "hydra.launcher.tasks_per_node=2: each task would run the "
                                        "whole job, with its own MLflow run"),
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
def test_ddp_in_a_slurm_job_spawns_its_ranks_in_one_world_and_keeps_one_run(slurm_cluster, tmp_path,
                                                                          shared_cache):
    """One SLURM task, two devices, ddp_spawn (what trainer=ddp with hydra/launcher=slurm_gpu asks
    for, on CPUs): both ranks join one world (Lightning's SLURM environment would give each a
    world of its own, from SLURM's task count) and the job keeps one FINISHED run."""
    from mlflow.tracking import MlflowClient

    from vpcframe.tracking import names

    outputs = tmp_path / "outputs"
    args = ["-m", *TINY, "seed=0", "hydra/launcher=slurm_cpu", "hydra.launcher.partition=debug",
            "hydra.launcher.cpus_per_task=2", "hydra.launcher.mem_gb=6", "trainer.num_threads=1",
            "trainer.accelerator=cpu", "trainer.devices=2", "trainer.strategy=ddp_spawn"]
    check(run_vpcframe(args, outputs, shared_cache, env=slurm_cluster.env, timeout=900))
    logs = "".join(p.read_text(errors="replace")
                   for p in outputs.glob("multiruns/*/*/.submitit/*/*_log.*"))
    assert "GLOBAL_RANK: 0, MEMBER: 1/2" in logs and "GLOBAL_RANK: 1, MEMBER: 2/2" in logs, logs[-3000:]
    client = MlflowClient(f"sqlite:///{outputs}/mlflow.db")
    runs = client.search_runs([client.get_experiment_by_name("vpcframe").experiment_id])
    jobs = [r for r in runs if r.data.tags.get(names.PARENT_RUN_TAG)]
    assert len(jobs) == 1 and len(runs) == 2, [r.data.tags.get("mlflow.runName") for r in runs]
    assert all(r.info.status == "FINISHED" for r in runs)
    assert "train/loss_epoch" in jobs[0].data.metrics and "test/sr_top5" in jobs[0].data.metrics


def _fitting(outputs) -> bool:
    """Whether a SLURM task of the sweep under ``outputs`` has reached its fit."""
    return any("[5/7] fine-tune" in p.read_text(errors="replace")
               for p in outputs.glob("multiruns/*/*/.submitit/*/*_log.out"))


@pytest.mark.slow
@pytest.mark.slurm
def test_sigterm_to_the_submitter_cancels_the_array_and_ends_every_run_killed(
        slurm_cluster, tmp_path, shared_cache):
    import signal

    from mlflow_checks import only_sweep
    from scale_helpers import start_vpcframe

    outputs = tmp_path / "outputs"
    args = ["-m", *TINY, "seed=0,1,2", "hydra/launcher=slurm_cpu",
            "hydra.launcher.partition=debug", "hydra.launcher.cpus_per_task=1", "hydra.launcher.mem_gb=1",
            "hydra.launcher.timeout_min=30", "hydra.launcher.array_parallelism=1",
            "trainer.num_threads=1", "trainer.max_epochs=1000"]
    job = start_vpcframe(args, outputs, shared_cache, env=slurm_cluster.env)
    job.wait_until(lambda: _fitting(outputs), "the first task training")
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


def _squeue(env, *args: str) -> str:
    return subprocess.run(["squeue", "-h", *args], capture_output=True, text=True, env=env,
                          timeout=30).stdout.strip()


#: (what makes the held array unable to start, how it is undone, the reason squeue gives)
NEVER_STARTS = {
    "partition-maxtime": (["PartitionName=debug", "MaxTime=1"],
                          ["PartitionName=debug", "MaxTime=INFINITE"], "Reason=PartitionTimeLimit"),
    "node-drained": (["NodeName={node}", "State=DRAIN", "Reason=vpcframe-test"],
                     ["NodeName={node}", "State=RESUME"], "Reason=Nodes required for job are DOWN"),
}


@pytest.mark.slow
@pytest.mark.slurm
@pytest.mark.parametrize("case", list(NEVER_STARTS))
def test_a_job_pending_for_a_reason_that_cannot_clear_is_cancelled_in_one_line(
        slurm_cluster, tmp_path, shared_cache, case):
    """The request passes the preflight and is submitted held; then the partition's MaxTime is
    lowered below it (or its only node drained) and the array released: SLURM leaves it PENDING
    for ever. The submitter cancels it, ends the parent run FAILED and prints one line (exit 1)."""
    import socket

    from mlflow_checks import only_sweep
    from scale_helpers import start_vpcframe

    node = socket.gethostname().split(".")[0]
    change, undo, reason = NEVER_STARTS[case]
    change, undo = [a.format(node=node) for a in change], [a.format(node=node) for a in undo]
    env = slurm_cluster.env
    outputs = tmp_path / "outputs"
    args = ["-m", *TINY, "seed=0,1", "hydra/launcher=slurm_cpu", "hydra.launcher.partition=debug",
            "hydra.launcher.cpus_per_task=1", "hydra.launcher.mem_gb=1",
            "hydra.launcher.timeout_min=30", "++hydra.launcher.additional_parameters.hold=true"]
    job, array = start_vpcframe(args, outputs, shared_cache, env=env), None
    try:
        job.wait_until(lambda: "JobHeldUser" in _squeue(env, "-o", "%i %r"), "the held array")
        array = _squeue(env, "-o", "%i").split("_")[0]
        subprocess.run(["scontrol", "update", *change], env=env, check=True, timeout=30)
        subprocess.run(["scontrol", "release", array], env=env, check=True, timeout=30)
        assert job.finish(timeout=180) == 1, job.stderr[-3000:]
    finally:
        subprocess.run(["scontrol", "update", *undo], env=env, timeout=30)
        if array:
            subprocess.run(["scancel", array], env=env, timeout=30)
    lines = [ln for ln in job.stderr.splitlines() if ln.startswith("vpcframe:")]
    assert len(lines) == 1, job.stderr[-3000:]
    assert lines[0].startswith(f"vpcframe: error: SLURM job {array}_") and \
        f"PENDING with {reason}" in lines[0] and f"cancelled job {array}" in lines[0] \
        and "ended FAILED" in lines[0], lines[0]
    assert "Traceback" not in job.stderr
    assert _squeue(env) == ""  # nothing left queued
    sweep = only_sweep(f"sqlite:///{outputs}/mlflow.db")
    assert sweep.parent.info.status == "FAILED" and sweep.parent.info.end_time is not None
    assert sweep.children == []


def _seconds(text: str) -> int:
    """A SLURM elapsed time (``M:SS``, ``H:MM:SS``, ``D-HH:MM:SS``) in seconds."""
    days, _, rest = text.strip().rpartition("-")
    total = 0
    for part in rest.split(":"):
        total = total * 60 + int(part)
    return total + int(days or 0) * 86400


@pytest.mark.slow
@pytest.mark.slurm
def test_a_job_at_its_time_limit_is_requeued_and_resumes_its_fit(slurm_cluster, tmp_path,
                                                                 shared_cache):
    """A real time limit with submitit's USR2 before it: once the first run has logged an epoch,
    the job's TimeLimit is cut so that SLURM signals it now (a minute's limit from the start
    would race the machine's speed); submitit requeues it after vpcframe saved the resume
    checkpoint and ended the run KILLED; the requeued job (its time given back) resumes the
    fit from that checkpoint and ends FINISHED with the remaining epochs; the parent FINISHED."""
    import math
    from pathlib import Path

    from mlflow.tracking import MlflowClient
    from mlflow_checks import only_sweep
    from scale_helpers import start_vpcframe

    from vpcframe.tracking import names

    env = {**slurm_cluster.env, "VPCFRAME_TRAINER_CALLBACKS": "slow_fit:SlowBatches",
           "SLOW_BATCH_S": "1.0", "PYTHONPATH": os.pathsep.join(
               filter(None, [str(Path(__file__).parent), os.environ.get("PYTHONPATH")]))}
    outputs, epochs = tmp_path / "outputs", 6
    args = ["-m", *TINY, "seed=0", "hydra/launcher=slurm_cpu", "hydra.launcher.partition=debug",
            "hydra.launcher.cpus_per_task=1", "hydra.launcher.mem_gb=1", "trainer.num_threads=1",
            "hydra.launcher.timeout_min=5", "hydra.launcher.signal_delay_s=120",
            "hydra.launcher.max_num_timeout=1", f"trainer.max_epochs={epochs}"]
    job = start_vpcframe(args, outputs, shared_cache, env=env)
    uri = f"sqlite:///{outputs}/mlflow.db"

    def val_steps(run_id: str) -> list[int]:
        return [m.step for m in MlflowClient(uri).get_metric_history(run_id, "val/loss")]

    def children():
        client = MlflowClient(uri)
        exp = client.get_experiment_by_name("vpcframe")
        runs = client.search_runs([exp.experiment_id]) if exp is not None else []
        return [r for r in runs if r.data.tags.get(names.PARENT_RUN_TAG)]

    job.wait_until(lambda: _fitting(outputs), "the first run fitting")  # the store exists
    job.wait_until(lambda: any(val_steps(r.info.run_id) for r in children()),
                   "an epoch of the first run", timeout=600)
    task = _squeue(env, "-t", "RUNNING", "-o", "%i")
    elapsed = _seconds(_squeue(env, "-j", task, "-o", "%M"))
    # 60-120 s left: within signal_delay_s, so SLURM sends USR2 at its next time-limit check
    # (every 30 s), while the fit (6 epochs of 9 batches of >= 1 s) still runs
    limit = math.ceil((elapsed + 60) / 60)
    subprocess.run(["scontrol", "update", f"JobId={task}", f"TimeLimit={limit}"], env=env,
                   check=True, timeout=30)

    def restarts() -> str:
        out = subprocess.run(["scontrol", "show", "job", "-o", task], capture_output=True,
                             text=True, env=env, timeout=30).stdout
        return next((f.split("=")[1] for f in out.split() if f.startswith("Restarts=")), "0")

    job.wait_until(lambda: restarts() == "1", "the job requeued", timeout=300)
    subprocess.run(["scontrol", "update", f"JobId={task}", "TimeLimit=5"], env=env, check=True,
                   timeout=30)  # the requeued job has its whole time again
    assert job.finish(timeout=600) == 0, job.stderr[-3000:]

    assert _squeue(env) == ""
    sweep = only_sweep(uri)
    first, second = sorted(sweep.children, key=lambda r: r.info.start_time)
    assert (first.info.status, second.info.status) == ("KILLED", "FINISHED")
    assert second.data.tags[names.RESUMED_FROM_TAG] == first.info.run_id
    assert second.data.tags["slurm.restart_count"] == "1" and "slurm.restart_count" not in first.data.tags
    assert first.data.tags["slurm.job_id"] == second.data.tags["slurm.job_id"]
    before, after = val_steps(first.info.run_id), val_steps(second.info.run_id)
    assert before and after and max(before) < min(after), (before, after)  # resumed past epoch 0
    assert len(before) + len(after) == epochs, (before, after)  # every epoch once
    assert "test/sr_top5" in second.data.metrics
    job_dir = Path(second.data.tags[names.OUTPUT_DIR_TAG])
    assert not (job_dir / "INTERRUPTED").exists()  # the requeued job finished the folder
    assert sweep.parent.info.status == "FINISHED"
    log = "".join(p.read_text(errors="replace") for p in outputs.glob("multiruns/*/*/.submitit/*/*_log.*"))
    assert "requeueing" in log and "Requeued job" in log, log[-3000:]
