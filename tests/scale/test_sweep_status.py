"""Honest status of a sweep stopped by a real signal: between two jobs of a basic sweep the
parent run ends KILLED (not FAILED) and the one line says which jobs finished and how many
never started (no job was KILLED, no folder marked INTERRUPTED)."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest
from mlflow_checks import only_sweep, sweep_dirs
from scale_helpers import TINY, start_vpcframe

pytestmark = pytest.mark.slow

HERE = Path(__file__).parent


def test_a_signal_between_two_jobs_ends_the_parent_killed_and_says_what_ran(tmp_path, shared_cache):
    pause = tmp_path / "pause"
    pause.mkdir()
    env = {**os.environ, "PAUSE_DIR": str(pause), "PAUSE_SECONDS": "120",
           "PYTHONPATH": os.pathsep.join(filter(None, [str(HERE), os.environ.get("PYTHONPATH")]))}
    outputs = tmp_path / "outputs"
    job = start_vpcframe(["-m", *TINY, "seed=0,1,2",
                          "+hydra.callbacks.pause._target_=pause_callback.PauseAfterJob"],
                         outputs, shared_cache, env=env)
    deadline = time.monotonic() + 600
    while not (pause / "ended-0").exists():
        assert job.proc.poll() is None and time.monotonic() < deadline, job.stderr[-3000:]
        time.sleep(0.2)
    job.proc.send_signal(signal.SIGTERM)  # job 0 has ended, job 1 has not started
    assert job.finish(timeout=120) == 143, job.stderr[-3000:]

    lines = [ln for ln in job.stderr.splitlines() if ln.startswith("vpcframe:")]
    assert len(lines) == 1, job.stderr[-3000:]
    (line,) = lines
    assert "SIGTERM" in line and "1 of 3 jobs FINISHED (#0 " in line and "2 never started" in line, line
    assert "INTERRUPTED" not in line and "ended KILLED" in line, line
    sweep = only_sweep(f"sqlite:///{outputs}/mlflow.db")
    assert sweep.parent.info.status == "KILLED" and sweep.parent.info.end_time is not None
    assert [r.info.status for r in sweep.children] == ["FINISHED"]
    (sweep_dir,) = sweep_dirs(outputs)
    assert not list(sweep_dir.glob("*/INTERRUPTED"))
