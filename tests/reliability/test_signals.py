"""SIGTERM / SIGINT at several stages of a real job: the MLflow run ends KILLED with an end
time, the job folder is marked INTERRUPTED, the process exits 143 / 130 with one line."""

from __future__ import annotations

import signal
import time

import pytest
from reliability_helpers import TINY, job_dirs, only_run, start

pytestmark = pytest.mark.slow

QUICK_FIT = ["trainer.limit_train_batches=0.25", "plots.enabled=false"]

# (case id, signal, extra overrides, log line that says the stage has started, delay after it,
#  whether the cache must be fresh so that the stage has work to do)
CASES = [
    ("world-generation", signal.SIGTERM, [], r"generating synthetic world", 0.5, True),
    ("appearance-features", signal.SIGINT, ["strategy=location_appearance"],
     r"\[2/7\] appearance features", 1.0, True),
    ("fit", signal.SIGTERM, QUICK_FIT, r"Loading `train_dataloader`", 2.0, False),
    ("fit-sigint", signal.SIGINT, QUICK_FIT, r"Loading `train_dataloader`", 2.0, False),
    ("evaluate", signal.SIGTERM, QUICK_FIT, r"\[6/7\] evaluate", 1.0, False),
]


@pytest.fixture(scope="module")
def warm_cache(tmp_path_factory):
    return tmp_path_factory.mktemp("warm-cache")


@pytest.mark.parametrize("case,signum,extra,pattern,delay,fresh", CASES, ids=[c[0] for c in CASES])
def test_signal_ends_run_killed_and_marks_job(tmp_path, warm_cache, case, signum, extra, pattern,
                                              delay, fresh):
    cache = tmp_path / "cache" if fresh else warm_cache
    outputs = tmp_path / "outputs"
    job = start([*TINY, *extra], outputs, cache)
    job.wait_for(pattern)
    time.sleep(delay)
    job.send(signum)
    t0 = time.monotonic()
    rc = job.finish(timeout=120)
    assert time.monotonic() - t0 < 60, "the job took too long to stop"

    assert rc == 128 + signum, (rc, job.stderr[-3000:])
    lines = [ln for ln in job.stderr.splitlines() if ln.startswith("vpcframe:")]
    assert len(lines) == 1 and signal.Signals(signum).name in lines[0], job.stderr[-3000:]
    assert "Traceback" not in job.stderr, job.stderr[-3000:]

    run = only_run(f"sqlite:///{outputs}/mlflow.db")
    assert run.info.status == "KILLED"
    assert run.info.end_time is not None and run.info.end_time >= run.info.start_time

    (job_dir,) = job_dirs(outputs)
    marker = job_dir / "INTERRUPTED"
    assert marker.is_file() and signal.Signals(signum).name in marker.read_text()
    assert not (job_dir / "metrics.json").exists()


def test_signalled_sweep_ends_its_parent_killed(tmp_path, warm_cache):
    """SIGTERM during a sweep's first job: that job's run and the sweep's parent run end KILLED
    (the parent was FAILED before it read its children), no later job starts, exit 143."""
    from mlflow.tracking import MlflowClient

    from vpcframe.tracking import names

    outputs = tmp_path / "outputs"
    job = start(["-m", *TINY, *QUICK_FIT, "seed=0,1"], outputs, warm_cache)
    job.wait_for(r"Loading `train_dataloader`")
    time.sleep(2.0)
    job.send(signal.SIGTERM)
    assert job.finish(timeout=120) == 143, job.stderr[-3000:]

    client = MlflowClient(f"sqlite:///{outputs}/mlflow.db")
    runs = client.search_runs([client.get_experiment_by_name("vpcframe").experiment_id])
    (parent,) = [r for r in runs if r.data.tags.get(names.SWEEP_PARENT_TAG) == "true"]
    children = [r for r in runs if r.data.tags.get(names.PARENT_RUN_TAG) == parent.info.run_id]
    assert [c.info.status for c in children] == ["KILLED"] and len(runs) == 2
    assert parent.info.status == "KILLED" and parent.info.end_time is not None


def test_a_second_signal_while_unwinding_exits_at_once(tmp_path):
    """The first SIGTERM unwinds the job (here: a clean-up that would take a minute); a second
    signal during that exits immediately, with the first signal's status and one line."""
    import subprocess
    import sys
    import textwrap

    script = textwrap.dedent("""
        import time
        from vpcframe.cli import signals
        signals.install()
        print("ready", flush=True)
        try:
            while True:
                time.sleep(0.05)
        except signals.JobInterrupted:
            print("unwinding", flush=True)
            time.sleep(60)  # a slow clean-up (ending a run on a slow server, say)
            print("clean-up finished", flush=True)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "ready"
    proc.send_signal(signal.SIGTERM)
    assert proc.stdout.readline().strip() == "unwinding"
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=30)
    assert time.monotonic() - t0 < 10
    assert proc.returncode == 143, (proc.returncode, err)
    assert "clean-up finished" not in out
    assert err.strip().splitlines() == ["vpcframe: SIGINT again: exiting at once"], err
