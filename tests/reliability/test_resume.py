"""Checkpoint on interruption and every N steps; a rerun of the same config with resume=true
continues from it and ends with the same metrics as an uninterrupted run (CPU, same seed)."""

from __future__ import annotations

import re
import signal

import pytest
from mlflow.tracking import MlflowClient
from reliability_helpers import TINY, job_dirs, run, start

from vpcframe.training.checkpoints import CKPT_NAME, RESUMED_FROM_TAG

pytestmark = pytest.mark.slow

ARGS = [*TINY, "plots.enabled=false", "trainer.num_threads=1",
        "trainer.checkpoint_every_n_steps=3"]


def _metrics(stdout: str) -> dict[str, float]:
    block = stdout.split("results:")[-1]
    return {m.group(1): float(m.group(2))
            for m in re.finditer(r"^\s+(\S+/\S+)\s+(\S+)$", block, flags=re.M)}


def _runs(outputs):
    client = MlflowClient(f"sqlite:///{outputs}/mlflow.db")
    exp = client.get_experiment_by_name("vpcframe")
    return sorted(client.search_runs([exp.experiment_id]), key=lambda r: r.info.start_time)


def test_interrupted_fit_resumes_to_the_same_metrics(tmp_path, shared_cache):
    reference = run(ARGS, tmp_path / "ref", shared_cache)
    assert reference.proc.returncode == 0, reference.stderr[-3000:]
    expected = _metrics(reference.stdout)
    assert "test/sr_top5" in expected
    assert not list((tmp_path / "ref" / "resume").rglob(CKPT_NAME))  # finished: nothing kept

    outputs = tmp_path / "out"
    job = start(ARGS, outputs, shared_cache)
    job.wait_for(r"checkpoint at step 3 \(every_n_steps\)")
    job.send(signal.SIGTERM)
    assert job.finish(300) == 143, job.stderr[-3000:]
    assert re.search(r"checkpoint at step \d+ \(interrupted", job.stdout)
    (ckpt,) = list((outputs / "resume").rglob(CKPT_NAME))
    (interrupted,) = _runs(outputs)
    assert interrupted.info.status == "KILLED"
    assert (job_dirs(outputs)[0] / "INTERRUPTED").is_file()

    resumed = run([*ARGS, "resume=true"], outputs, shared_cache)
    assert resumed.proc.returncode == 0, resumed.stderr[-3000:]
    assert "resuming fit from" in resumed.stdout
    assert _metrics(resumed.stdout) == expected
    first, second = _runs(outputs)
    assert second.info.status == "FINISHED"
    assert second.data.tags[RESUMED_FROM_TAG] == first.info.run_id
    assert not ckpt.exists()


def test_missing_explicit_checkpoint_is_one_line(tmp_path, shared_cache):
    job = run([*TINY, f"trainer.ckpt_path={tmp_path}/nope.ckpt"], tmp_path / "o", shared_cache,
              timeout=300)
    assert job.proc.returncode == 1
    lines = [ln for ln in job.stderr.splitlines() if ln.startswith("vpcframe: error:")]
    assert len(lines) == 1 and "trainer.ckpt_path" in lines[0] and "nope.ckpt" in lines[0], \
        job.stderr[-2000:]
    assert "Traceback" not in job.stderr
