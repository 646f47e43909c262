"""``mlflow models serve`` of a run's model on 127.0.0.1: a batch of test images posted to
``/invocations`` gets the run's top-5."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from vpcframe.serving.topk import top_class_matrix
from vpcframe.testing import console_script

pytestmark = [pytest.mark.slow, pytest.mark.long]


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def wait_ready(url: str, proc: subprocess.Popen, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise AssertionError(f"mlflow models serve exited with {proc.returncode}")
        try:
            with urllib.request.urlopen(url, timeout=2) as answer:
                if answer.status == 200:
                    return
        except (urllib.error.URLError, OSError):
            time.sleep(1)
    raise AssertionError(f"{url} did not answer within {timeout} s")


def group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
        return True
    except ProcessLookupError:
        return False


def stop_group(proc: subprocess.Popen, grace: float = 30) -> bool:
    """SIGTERM the process group of ``proc``; SIGKILL what is left after ``grace`` seconds.
    True when the whole group ended on SIGTERM."""
    os.killpg(proc.pid, signal.SIGTERM)
    deadline = time.monotonic() + grace
    while time.monotonic() < deadline:
        proc.poll()  # reap the leader, so that it does not count as alive
        if not group_alive(proc.pid):
            return True
        time.sleep(0.5)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    return False


def test_served_model_answers_a_batch_with_the_runs_top5(tiny_run, tmp_path):
    port = free_port()
    # mlflow starts `uvicorn` by name: the environment's bin folder must be on PATH
    path = f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"
    env = {**os.environ, "MLFLOW_TRACKING_URI": tiny_run.uri, "PATH": path}
    proc = subprocess.Popen(
        [console_script("mlflow"), "models", "serve", "-m", f"runs:/{tiny_run.run_id}/model",
         "--env-manager", "local", "-h", "127.0.0.1", "-p", str(port), "--workers", "1"],
        env=env, cwd=tmp_path, stdout=open(tmp_path / "serve.log", "w"), stderr=subprocess.STDOUT,
        start_new_session=True)  # its own process group: the server's workers stop with it
    try:
        wait_ready(f"http://127.0.0.1:{port}/ping", proc, timeout=180)
        batch = tiny_run.test_images[:16]
        body = json.dumps({"inputs": batch.tolist(), "params": {"top_k": 5}}).encode()
        request = urllib.request.Request(f"http://127.0.0.1:{port}/invocations", data=body,
                                         headers={"Content-Type": "application/json"})
        with urllib.request.urlopen(request, timeout=120) as answer:
            served = pd.DataFrame(json.loads(answer.read())["predictions"])
    finally:
        stopped = stop_group(proc) if group_alive(proc.pid) else True
    run_rows = pd.read_csv(tiny_run.job_dir / "predictions.csv").iloc[:16]
    assert (top_class_matrix(served) == top_class_matrix(run_rows)).all()
    assert np.allclose(served["score_1"], run_rows["score_1"], atol=1e-6)
    assert stopped and not group_alive(proc.pid)  # the server and its workers ended on SIGTERM
