"""Honest status of a sweep stopped by a real signal, with the basic, joblib and submitit_local
launchers: the parent run ends KILLED (not FAILED), every child run that had started ends
KILLED (none RUNNING), and the one line says which jobs finished, which were interrupted and
how many never started. ``hydra.sweeper.max_batch_size=1`` makes the sweeper launch one job at
a time with every launcher, so "between two jobs" exists for each."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest
from mlflow_checks import job_logs, only_sweep, sweep_dirs
from scale_helpers import TINY, start_vpcframe

pytestmark = pytest.mark.slow

HERE = Path(__file__).parent
LAUNCHERS = {"basic": [], "joblib": ["hydra/launcher=joblib", "hydra.launcher.n_jobs=1"],
             "submitit_local": ["hydra/launcher=submitit_local"]}
ONE_AT_A_TIME = ["hydra.sweeper.max_batch_size=1", "trainer.num_threads=1"]


def _env(**extra: str) -> dict[str, str]:
    return {**os.environ, **extra,
            "PYTHONPATH": os.pathsep.join(filter(None, [str(HERE), os.environ.get("PYTHONPATH")]))}


def _the_line(job) -> str:
    lines = [ln for ln in job.stderr.splitlines() if ln.startswith("vpcframe:")]
    assert len(lines) == 1, job.stderr[-3000:]
    return lines[0]


@pytest.mark.parametrize("launcher", list(LAUNCHERS))
def test_a_signal_between_two_jobs_ends_the_parent_killed_and_says_what_ran(
        launcher, tmp_path, shared_cache):
    pause = tmp_path / "pause"
    pause.mkdir()
    outputs = tmp_path / "outputs"
    job = start_vpcframe(["-m", *TINY, "seed=0,1,2", *LAUNCHERS[launcher], *ONE_AT_A_TIME,
                          "+hydra.callbacks.pause._target_=pause_callback.PauseAfterJob"],
                         outputs, shared_cache, env=_env(PAUSE_DIR=str(pause), PAUSE_SECONDS="120"))
    job.wait_until((pause / "ended-0").exists, "job 0 ended")
    job.proc.send_signal(signal.SIGTERM)  # job 0 has ended, job 1 has not started
    assert job.finish(timeout=180) == 143, job.stderr[-3000:]

    line = _the_line(job)
    assert "SIGTERM" in line and "1 of 3 jobs FINISHED (#0 " in line and "2 never started" in line, line
    assert "INTERRUPTED" not in line and "ended KILLED" in line, line
    sweep = only_sweep(f"sqlite:///{outputs}/mlflow.db")
    assert sweep.parent.info.status == "KILLED" and sweep.parent.info.end_time is not None
    assert [r.info.status for r in sweep.children] == ["FINISHED"]
    (sweep_dir,) = sweep_dirs(outputs)
    assert not list(sweep_dir.glob("*/INTERRUPTED"))


@pytest.mark.parametrize("launcher,signum", [("joblib", signal.SIGTERM),
                                             ("submitit_local", signal.SIGINT)])
def test_a_signal_during_a_job_ends_it_and_the_parent_killed_and_says_what_ran(
        launcher, signum, tmp_path, shared_cache):
    outputs = tmp_path / "outputs"
    job = start_vpcframe(["-m", *TINY, "seed=0,1,2", *LAUNCHERS[launcher], *ONE_AT_A_TIME,
                          "trainer.max_epochs=1000"], outputs, shared_cache, env=_env())
    job.wait_until(lambda: any("[5/7] fine-tune" in p.read_text(errors="replace")
                               for p in job_logs(outputs)), "job 0 fitting")
    job.proc.send_signal(signum)
    assert job.finish(timeout=240) == 128 + signum, job.stderr[-3000:]

    line = _the_line(job)
    assert signal.Signals(signum).name in line, line
    assert "1 of 3 jobs KILLED, job folder marked INTERRUPTED (#0 " in line, line
    assert "2 never started" in line and "FINISHED" not in line, line
    sweep = only_sweep(f"sqlite:///{outputs}/mlflow.db")
    assert sweep.parent.info.status == "KILLED" and sweep.parent.info.end_time is not None
    assert [r.info.status for r in sweep.children] == ["KILLED"]
    assert all(r.info.end_time is not None for r in sweep.children)
    (sweep_dir,) = sweep_dirs(outputs)
    assert [p.parent.name for p in sweep_dir.glob("*/INTERRUPTED")] == ["0"]
