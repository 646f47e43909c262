"""A really full disk: small tmpfs mounts (root only; skipped where mounting is not allowed).

- the SQLite store created on a full disk: one line, no half-created store left; a store left
  half-created (as MLflow alone leaves it) is repaired by the next run;
- the disk filling mid-run (outputs on a 3 MB tmpfs): run FAILED with an end time, one line;
- the image cache on a full disk: one line naming the folder, the bytes needed and free, no
  SIGBUS (used to kill the job with exit 135 and no message).
"""

from __future__ import annotations

import logging
import subprocess
import sys
import uuid

import numpy as np
import pytest
from mlflow.tracking import MlflowClient
from PIL import Image
from reliability_helpers import TINY, job_dirs, only_run, run

from vpcframe.config.resolvers import sqlite_uri
from vpcframe.tracking.store import prepare_store

pytestmark = pytest.mark.slow


@pytest.fixture
def tmpfs(tmp_path):
    """``mount(size)`` mounts a fresh tmpfs of ``size`` (``"1m"``) and returns its folder;
    ``resize(folder, size)`` grows it. Unmounted after the test."""
    mounted = []

    def mount(size: str):
        folder = tmp_path / f"tmpfs-{uuid.uuid4().hex[:6]}"
        folder.mkdir()
        done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)],
                              capture_output=True, text=True)
        if done.returncode != 0:
            pytest.skip(f"cannot mount a tmpfs here: {done.stderr.strip()}")
        mounted.append(folder)
        return folder

    def resize(folder, size: str) -> None:
        subprocess.run(["mount", "-o", f"remount,size={size}", str(folder)], check=True)

    mount.resize = resize
    yield mount
    for folder in mounted:
        subprocess.run(["umount", "-l", str(folder)], capture_output=True)


def _error_lines(stderr: str) -> list[str]:
    return [ln for ln in stderr.splitlines() if ln.startswith("vpcframe: error:")]


def test_store_created_on_a_full_disk_is_one_line_and_leaves_nothing(tmp_path, tmpfs):
    outputs = tmpfs("1m")
    job = run([*TINY, "extractor=colorhist", f"hydra.run.dir={tmp_path / 'job'}"], outputs,
              tmp_path / "cache", timeout=300)
    assert job.proc.returncode == 1, job.stderr[-3000:]
    assert _error_lines(job.stderr) == [
        f"vpcframe: error: no space left on device writing {outputs}/mlflow.db"], job.stderr[-3000:]
    assert "Traceback" not in job.stderr and len(job.stderr.splitlines()) < 10  # was 123 lines
    assert not (outputs / "mlflow.db").exists()
    assert not [p for p in outputs.iterdir() if p.name.endswith(".db")]  # no temporary left
    tmpfs.resize(outputs, "64m")  # space freed: the next run creates the store
    uri = sqlite_uri(str(outputs / "mlflow.db"))
    experiment_id = prepare_store(uri, "vpcframe")
    assert MlflowClient(uri).get_experiment(experiment_id).name == "vpcframe"


def test_half_created_store_is_repaired_with_one_warning(tmpfs, caplog):
    outputs = tmpfs("600k")  # MLflow's migrations stop half-way (a later open: "already exists")
    uri = sqlite_uri(str(outputs / "mlflow.db"))
    # What the store's creation used to leave on a full disk: MLflow alone, in the file itself.
    code = ("from mlflow.tracking import MlflowClient\n"
            f"MlflowClient({uri!r}).search_experiments()\n")
    made = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert made.returncode != 0 and (outputs / "mlflow.db").is_file()
    tmpfs.resize(outputs, "64m")
    with caplog.at_level(logging.WARNING):
        experiment_id = prepare_store(uri, "vpcframe")
    warnings = [r.getMessage() for r in caplog.records if "half-created" in r.getMessage()]
    assert len(warnings) == 1 and str(outputs / "mlflow.db") in warnings[0]
    assert [p.name for p in outputs.glob("mlflow.db.broken-*")]  # kept, not deleted
    client = MlflowClient(uri)
    created = client.create_run(experiment_id)
    client.set_terminated(created.info.run_id, "FINISHED")
    assert client.get_run(created.info.run_id).info.status == "FINISHED"


def test_disk_filling_mid_run_ends_the_run_failed_with_one_line(tmp_path, tmpfs):
    outputs = tmpfs("3m")
    job = run([*TINY, "extractor=colorhist"], outputs, tmp_path / "cache", timeout=600)
    assert job.proc.returncode == 1, job.stderr[-3000:]
    lines = _error_lines(job.stderr)
    assert len(lines) == 1 and lines[0].startswith("vpcframe: error: no space left on device"), \
        job.stderr[-3000:]
    assert "Traceback" not in job.stderr
    assert len([ln for ln in job.stderr.splitlines() if "%|" not in ln]) < 20  # was 332 lines
    found = only_run(sqlite_uri(str(outputs / "mlflow.db")))
    assert found.info.status == "FAILED" and found.info.end_time is not None
    (job_dir,) = job_dirs(outputs)
    assert (job_dir / "FAILED").is_file()
    assert not list(outputs.glob(".mlflow.db.reserve.*"))  # the reserve was given back


def _images(folder, n: int) -> list:
    folder.mkdir()
    rng = np.random.default_rng(0)
    paths = []
    for i in range(n):
        path = folder / f"{i:03d}.png"
        Image.fromarray(rng.integers(0, 255, (64, 64, 3), dtype=np.uint8)).save(path)
        paths.append(path)
    return paths


def test_image_cache_on_a_full_disk_is_one_error_not_sigbus(tmp_path, tmpfs):
    sources = _images(tmp_path / "images", 40)
    cache = tmpfs("256k")
    code = ("import sys\nfrom pathlib import Path\n"
            "from vpcframe.data.image_cache import load_or_build\n"
            "from vpcframe.data.image_io import ImageTransform\n"
            "paths = [Path(p) for p in sys.argv[2:]]\n"
            "try:\n"
            "    load_or_build(paths, ImageTransform(image_size=64), Path(sys.argv[1]),"
            " progress=False)\n"
            "except OSError as exc:\n"
            "    print('OSError', exc.errno, exc.filename)\n")
    done = subprocess.run([sys.executable, "-c", code, str(cache), *map(str, sources)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, (done.returncode, done.stderr[-2000:])  # not -7 (SIGBUS)
    needed = 128 + 40 * 64 * 64 * 3
    assert f"OSError 28 {cache}/images (the image cache needs {needed} bytes," in done.stdout
    assert not [p for p in (cache / "images").iterdir() if p.suffix == ".npy"]
