"""SIGTERM / SIGINT at several stages of a real job: the MLflow run ends KILLED with an end
time, the job folder is marked INTERRUPTED, the process exits 143 / 130 with one line."""

from __future__ import annotations

import signal
import subprocess
import time

import pytest
from mlflow.tracking import MlflowClient
from reliability_helpers import TINY, job_dirs, only_run, start

pytestmark = pytest.mark.slow

QUICK_FIT = ["trainer.limit_train_batches=0.25", "plots.enabled=false"]
# The stage a signal is aimed at must outlast the delay on a fast machine too: QUICK_FIT's fit
# takes ~1 s and the tiny world's evaluation ~0.4 s on an AVX-512 AMD EPYC (session 13), where
# the signal then came after the stage. The job is stopped long before 100 epochs end.
LONG_FIT = ["trainer.max_epochs=100", "plots.enabled=false"]
# One image at a time through eager torch: ~1.5 s for the 250 test images on that machine.
SLOW_EVALUATION = [*QUICK_FIT, "data.eval_batch_size=1", "trainer.inference_engine=torch"]

# (case id, signal, extra overrides, log line that says the stage has started, delay after it,
#  whether the cache must be fresh so that the stage has work to do)
CASES = [
    ("world-generation", signal.SIGTERM, [], r"generating synthetic world", 0.5, True),
    ("appearance-features", signal.SIGINT, ["strategy=location_appearance"],
     r"\[2/7\] appearance features", 1.0, True),
    ("fit", signal.SIGTERM, LONG_FIT, r"Loading `train_dataloader`", 2.0, False),
    ("fit-sigint", signal.SIGINT, LONG_FIT, r"Loading `train_dataloader`", 2.0, False),
    # A closed terminal or ssh session (issue #27 item 7): exit 129, like SIGTERM otherwise.
    ("fit-sighup", signal.SIGHUP, LONG_FIT, r"Loading `train_dataloader`", 2.0, False),
    ("evaluate", signal.SIGTERM, SLOW_EVALUATION, r"\[6/7\] evaluate", 0.2, False),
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
    if case.startswith("fit"):
        assert "checkpoint at step" in job.stdout and "(interrupted" in job.stdout


def test_ctrl_c_twice_during_fit_still_ends_the_run(tmp_path, warm_cache):
    """Issue #27 item 6: a second Ctrl-C while the first one's stop is under way exits at once
    (130), yet the run is ended KILLED with an end time and the folder marked (a bounded last
    write).

    The second signal is sent once the first one's handler has run (its log line is out): two
    signals sent while the main thread is inside one long native call (a convolution on a busy
    machine) reach Python's handler as one, which is an ordinary first Ctrl-C."""
    outputs = tmp_path / "outputs"
    job = start([*TINY, *LONG_FIT], outputs, warm_cache)
    job.wait_for(r"Loading `train_dataloader`")
    time.sleep(2.0)
    job.send(signal.SIGINT)
    job.wait_for(r"SIGINT received: stopping at the end of this training batch", timeout=60,
                 interval=0.02)
    job.send(signal.SIGINT)
    t0 = time.monotonic()
    assert job.finish(timeout=60) == 130, job.stderr[-3000:]
    assert time.monotonic() - t0 < 10
    assert "SIGINT again: exiting at once" in job.stderr
    run = only_run(f"sqlite:///{outputs}/mlflow.db")
    assert run.info.status == "KILLED" and run.info.end_time is not None
    (job_dir,) = job_dirs(outputs)
    assert "SIGINT" in (job_dir / "INTERRUPTED").read_text()


def test_sigkilled_job_is_ended_failed_by_cleanup(tmp_path, warm_cache):
    """Issue #27 item 8: a job killed with SIGKILL leaves its run RUNNING; ``vpcframe-runs
    cleanup`` ends it FAILED, tagged with the reason, and leaves a live job's run alone.

    The kill comes once the live job is past its own stale-run check (every job makes one
    right after its run starts, before ``[1/7]``): killed earlier, the live job may end the
    killed run itself and leave the cleanup nothing to do."""
    from vpcframe.testing import console_script
    from vpcframe.tracking import owner

    outputs = tmp_path / "outputs"
    uri = f"sqlite:///{outputs}/mlflow.db"
    job = start([*TINY, *LONG_FIT], outputs, warm_cache)
    job.wait_for(r"Loading `train_dataloader`")
    live = start([*TINY, *LONG_FIT, "seed=1"], outputs, warm_cache)  # still running at the cleanup
    live.wait_for(r"\[1/7\] load sessions")
    assert job.proc.poll() is None, "the first job ended before it could be killed"
    job.send(signal.SIGKILL)
    job.finish(60)
    cleanup = subprocess.run([console_script("vpcframe-runs"), "cleanup", "--tracking-uri", uri],
                             capture_output=True, text=True, timeout=120)
    live.send(signal.SIGKILL)
    live.finish(60)
    assert cleanup.returncode == 0, cleanup.stderr
    assert "1 stale run(s) ended FAILED" in cleanup.stdout
    client = MlflowClient(uri)
    runs = client.search_runs([client.get_experiment_by_name("vpcframe").experiment_id])
    by_pid = {r.data.tags[owner.PID_TAG]: r for r in runs}
    killed, alive = by_pid[str(job.proc.pid)], by_pid[str(live.proc.pid)]
    assert killed.info.status == "FAILED" and killed.info.end_time is not None
    assert f"owner process {job.proc.pid}" in killed.data.tags[owner.STALE_TAG]
    assert alive.info.status == "RUNNING" and owner.STALE_TAG not in alive.data.tags


def test_sigkilled_sweep_leaves_no_run_running_after_cleanup(tmp_path, warm_cache):
    """SIGKILL to a sweep's process during its first job (basic launcher: the job runs in that
    process): `vpcframe-runs cleanup` ends both the job's run and the sweep's parent run FAILED,
    each tagged with why (the parent is owned by the sweep's process as a job's run is by the
    job's; before, the parent stayed RUNNING for ever)."""
    from vpcframe.testing import console_script
    from vpcframe.tracking import names, owner

    outputs = tmp_path / "outputs"
    uri = f"sqlite:///{outputs}/mlflow.db"
    job = start(["-m", *TINY, *LONG_FIT, "seed=0,1"], outputs, warm_cache)
    job.wait_for(r"Loading `train_dataloader`")
    job.send(signal.SIGKILL)
    job.finish(60)
    parent, (child,) = _sweep_runs(outputs)
    assert parent.info.status == child.info.status == "RUNNING"
    cleanup = subprocess.run([console_script("vpcframe-runs"), "cleanup", "--tracking-uri", uri],
                             capture_output=True, text=True, timeout=120)
    assert cleanup.returncode == 0, cleanup.stderr
    assert "2 stale run(s) ended FAILED" in cleanup.stdout, cleanup.stdout
    parent, (child,) = _sweep_runs(outputs)
    assert child.data.tags[names.PARENT_RUN_TAG] == parent.info.run_id
    for run in (parent, child):
        assert run.info.status == "FAILED" and run.info.end_time is not None
        assert f"owner process {job.proc.pid}" in run.data.tags[owner.STALE_TAG]


def test_a_reused_pid_is_not_the_owner():
    """A live pid whose start time differs from the recorded one is another process."""
    import os
    import socket

    from vpcframe.tracking import owner

    mine = owner.owner_tags()
    assert mine[owner.PID_TAG] == str(os.getpid()) and owner.gone_reason(mine) is None
    reused = {**mine, owner.START_TAG: mine[owner.START_TAG] + "0"}
    assert "pid reused" in owner.gone_reason(reused)
    elsewhere = {**mine, owner.HOST_TAG: socket.gethostname() + "-other", owner.PID_TAG: "1"}
    assert owner.gone_reason(elsewhere) is None  # other hosts cannot be checked


def test_signalled_sweep_ends_its_parent_killed(tmp_path, warm_cache):
    """SIGTERM during a sweep's first job: that job's run and the sweep's parent run end KILLED
    (the parent was FAILED before it read its children), no later job starts, exit 143."""
    from mlflow.tracking import MlflowClient

    from vpcframe.tracking import names

    outputs = tmp_path / "outputs"
    job = start(["-m", *TINY, *LONG_FIT, "seed=0,1"], outputs, warm_cache)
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


JOBLIB_SWEEP = ["-m", "strategy=time,location", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2",
                *TINY, "trainer.max_epochs=5", "plots.enabled=false", "trainer.num_threads=1"]
BOTH_FITTING = r"(?s)Loading `train_dataloader`.*Loading `train_dataloader`"


def _sweep_runs(outputs):
    from vpcframe.tracking import names

    client = MlflowClient(f"sqlite:///{outputs}/mlflow.db")
    runs = client.search_runs([client.get_experiment_by_name("vpcframe").experiment_id])
    (parent,) = [r for r in runs if r.data.tags.get(names.SWEEP_PARENT_TAG) == "true"]
    return parent, [r for r in runs if r is not parent]


def _assert_workers_gone(children) -> None:
    import os

    from vpcframe.tracking import owner

    deadline = time.monotonic() + 10
    pids = {int(c.data.tags[owner.PID_TAG]) for c in children}
    while time.monotonic() < deadline and any(owner.process_start(p) for p in pids):
        time.sleep(0.2)
    assert pids and os.getpid() not in pids
    assert not [p for p in pids if owner.process_start(p)], "a worker outlived the sweep"


@pytest.mark.long
def test_sigterm_to_a_joblib_sweep_stops_its_workers(tmp_path, warm_cache):
    """Issue #27 item 2: SIGTERM to the sweep's process while both joblib workers fit: each
    worker stops its job (run KILLED) and exits, the parent run ends KILLED, exit 143 with
    one line; no job runs to its end."""
    outputs = tmp_path / "outputs"
    job = start(JOBLIB_SWEEP, outputs, warm_cache)
    job.wait_for(BOTH_FITTING, timeout=600)
    time.sleep(2.0)
    job.send(signal.SIGTERM)
    assert job.finish(timeout=240) == 143, job.stderr[-3000:]
    lines = [ln for ln in job.stderr.splitlines() if ln.startswith("vpcframe:")]
    assert len(lines) == 1 and "SIGTERM" in lines[0], job.stderr[-3000:]
    parent, children = _sweep_runs(outputs)
    assert sorted(c.info.status for c in children) == ["KILLED", "KILLED"]
    assert parent.info.status == "KILLED" and parent.info.end_time is not None
    _assert_workers_gone(children)


@pytest.mark.long
def test_ctrl_c_to_a_joblib_sweeps_process_group(tmp_path, warm_cache):
    """Ctrl-C reaches the sweep's process and its workers at once: no BrokenProcessPool (the
    workers' JobInterrupted pickles), no child run left RUNNING, exit 130."""
    from reliability_helpers import VPCFRAME, Job, env_without_tracking

    outputs = tmp_path / "outputs"
    outputs.mkdir()
    log_path, err_path = tmp_path / "sweep.stdout", tmp_path / "sweep.stderr"
    proc = subprocess.Popen([VPCFRAME, *JOBLIB_SWEEP, f"paths.outputs={outputs}",
                             f"paths.cache={warm_cache}"], stdout=log_path.open("w"),
                            stderr=err_path.open("w"), env=env_without_tracking(),
                            cwd=tmp_path, start_new_session=True)
    job = Job(proc, outputs, log_path, err_path)
    job.wait_for(BOTH_FITTING, timeout=600)
    time.sleep(2.0)
    import os

    os.killpg(proc.pid, signal.SIGINT)
    assert job.finish(timeout=240) == 130, job.stderr[-3000:]
    assert "BrokenProcessPool" not in job.stderr and "Traceback" not in job.stderr, job.stderr
    parent, children = _sweep_runs(outputs)
    assert children and all(c.info.status == "KILLED" for c in children), \
        [c.info.status for c in children]
    assert parent.info.status == "KILLED"
    _assert_workers_gone(children)


def test_job_interrupted_survives_pickling():
    """What a joblib worker sends back to the sweep's process (it used to raise on load)."""
    import pickle

    from vpcframe.cli.signals import JobInterrupted

    back = pickle.loads(pickle.dumps(JobInterrupted(signal.SIGINT)))
    assert isinstance(back, JobInterrupted) and back.signum == signal.SIGINT
    assert back.exit_code == 130 and str(back) == "interrupted by SIGINT"
