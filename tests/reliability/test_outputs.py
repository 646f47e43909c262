"""Unwritable outputs and a full disk: one line naming the file, the run ended FAILED, the job
folder marked (real processes; /dev/full gives ENOSPC on every write)."""

from __future__ import annotations

import pytest
from reliability_helpers import TINY, only_run, run

pytestmark = pytest.mark.slow


def _error_lines(stderr: str) -> list[str]:
    return [ln for ln in stderr.splitlines() if ln.startswith("vpcframe: error:")]


def test_tracking_store_in_an_unwritable_place_is_one_line(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    uri = f"sqlite:///{blocker}/mlflow.db"
    job = run([*TINY, f"tracking.uri={uri}"], tmp_path / "outputs", tmp_path / "cache", timeout=300)
    assert job.proc.returncode == 1
    (line,) = _error_lines(job.stderr)
    assert f"tracking.uri={uri} is unreachable" in line and "is not a folder" in line
    assert "Traceback" not in job.stderr and "[1/7]" not in job.stdout


def test_disk_full_before_the_run_is_one_line(tmp_path):
    job_dir = tmp_path / "job"
    job_dir.mkdir()
    (job_dir / "config.yaml").symlink_to("/dev/full")
    job = run([*TINY, f"hydra.run.dir={job_dir}"], tmp_path / "outputs", tmp_path / "cache",
              timeout=300)
    assert job.proc.returncode == 1
    (line,) = _error_lines(job.stderr)
    assert line == "vpcframe: error: no space left on device", job.stderr
    assert "Traceback" not in job.stderr
    assert (job_dir / "FAILED").is_file()


def test_disk_full_mid_run_ends_the_run_failed(tmp_path):
    job_dir = tmp_path / "job"
    job_dir.mkdir()
    (job_dir / "partition.csv").symlink_to("/dev/full")
    outputs = tmp_path / "outputs"
    job = run([*TINY, f"hydra.run.dir={job_dir}"], outputs, tmp_path / "cache", timeout=300)
    assert job.proc.returncode == 1
    (line,) = _error_lines(job.stderr)
    assert "no space left on device" in line, job.stderr
    found = only_run(f"sqlite:///{outputs}/mlflow.db")
    assert found.info.status == "FAILED" and found.info.end_time is not None
    assert "No space left" in (job_dir / "FAILED").read_text() or "no space" in (
        job_dir / "FAILED").read_text()
