"""The tracking server killed mid-run (a real ``mlflow server`` on 127.0.0.1, SIGKILLed): a
bounded wait (``tracking.server_timeout_s``), one line, the rest kept in the job folder, and
``vpcframe-sync`` uploading it and ending the run once the server is back."""

from __future__ import annotations

import os
import signal
import subprocess
import time

import pytest
from mlflow.tracking import MlflowClient
from mlflow_server import MlflowServer
from reliability_helpers import TINY, env_without_tracking, job_dirs, start

from vpcframe.testing import console_script

pytestmark = pytest.mark.slow

TIMEOUT_S = 8


def test_server_killed_mid_run_is_one_line_then_synced(tmp_path):
    server = MlflowServer(tmp_path / "server").start()
    outputs = tmp_path / "outputs"
    try:
        job = start([*TINY, "extractor=colorhist", "trainer.max_epochs=4", "plots.enabled=false",
                     f"tracking.uri={server.url}", f"tracking.server_timeout_s={TIMEOUT_S}"],
                    outputs, tmp_path / "cache", env=env_without_tracking())
        job.wait_for(r"\[\d/7\] fine-tune", timeout=600)
        client = MlflowClient(server.url)
        (run,) = client.search_runs([client.get_experiment_by_name("vpcframe").experiment_id])
        before_kill = len(job.stderr.splitlines())
        os.killpg(server.proc.pid, signal.SIGKILL)
        server.proc.wait(30)
        server.proc = None
        killed = time.monotonic()
        rc = job.finish(timeout=600)
        waited = time.monotonic() - killed
        stderr = job.stderr
        assert rc == 1, stderr[-3000:]
        lines = [ln for ln in stderr.splitlines() if ln.startswith("vpcframe: error:")]
        assert len(lines) == 1, stderr[-3000:]
        # Nothing but the line since the kill (262 lines with 10 tracebacks before).
        assert len(stderr.splitlines()) - before_kill <= 3, stderr[-3000:]
        (job_dir,) = job_dirs(outputs)
        assert lines[0].startswith(f"vpcframe: error: tracking.uri={server.url} stopped answering")
        assert f"vpcframe-sync {job_dir}" in lines[0]
        assert "Traceback" not in job.stdout + stderr
        # Bounded: the first failing call waits about TIMEOUT_S, every later one none.
        assert waited < 4 * TIMEOUT_S + 30, waited
        assert (job_dir / "unsynced" / "journal.jsonl").is_file()
        assert (job_dir / "FAILED").is_file()

        server.start()  # back, same port and store
        assert MlflowClient(server.url).get_run(run.info.run_id).info.status == "RUNNING"
        sync = subprocess.run([console_script("vpcframe-sync"), str(job_dir)], capture_output=True,
                              text=True, timeout=300, env=env_without_tracking())
        assert sync.returncode == 0, sync.stderr
        assert "run ended FAILED" in sync.stdout
        after = MlflowClient(server.url).get_run(run.info.run_id)
        assert after.info.status == "FAILED" and after.info.end_time is not None
        artifacts = {a.path for a in MlflowClient(server.url).list_artifacts(run.info.run_id)}
        assert "error.txt" in artifacts and "config.yaml" in artifacts
        assert (job_dir / "synced").is_dir() and not (job_dir / "unsynced").exists()
        again = subprocess.run([console_script("vpcframe-sync"), str(job_dir)],
                               capture_output=True, text=True, timeout=300)
        assert again.returncode == 1 and "nothing to sync" in again.stderr
    finally:
        server.stop()
