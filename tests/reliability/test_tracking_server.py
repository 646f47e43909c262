"""The tracking store at the start of a job: an unreachable server fails within seconds with
one line naming tracking.uri, before any data is loaded; credentials in the URI are never
written or printed (checked against a real local ``mlflow server``)."""

from __future__ import annotations

import socket
import threading
import time

import pytest
from mlflow.tracking import MlflowClient
from mlflow_server import MlflowServer, free_port
from reliability_helpers import TINY, job_dirs, run

from vpcframe.tracking.reachability import TrackingUnreachableError, check_tracking_uri

pytestmark = pytest.mark.slow

SECRET = "s3cretPW42"
QUICK_FIT = ["trainer.limit_train_batches=0.25", "plots.enabled=false"]


@pytest.fixture
def silent_server():
    """A TCP server that accepts connections and never answers (a hung proxy)."""
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    sock.listen(16)
    held: list[socket.socket] = []
    stop = threading.Event()

    def accept() -> None:
        sock.settimeout(0.2)
        while not stop.is_set():
            try:
                held.append(sock.accept()[0])
            except OSError:
                continue

    thread = threading.Thread(target=accept, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{sock.getsockname()[1]}"
    stop.set()
    thread.join()
    for conn in held:
        conn.close()
    sock.close()


def test_check_of_a_silent_server_gives_up_within_15_s(silent_server):
    t0 = time.monotonic()
    with pytest.raises(TrackingUnreachableError, match=r"tracking.uri=http://127.0.0.1:\d+ is unreach"):
        check_tracking_uri(silent_server)
    assert time.monotonic() - t0 <= 15.0


@pytest.mark.parametrize("kind", ["refused", "silent"])
def test_unreachable_server_fails_fast_with_one_line(tmp_path, silent_server, kind):
    uri = (f"http://user:{SECRET}@127.0.0.1:{free_port()}" if kind == "refused"
           else silent_server.replace("http://", f"http://user:{SECRET}@"))
    t0 = time.monotonic()
    job = run([*TINY, f"tracking.uri={uri}"], tmp_path / "outputs", tmp_path / "cache",
              timeout=200)
    elapsed = time.monotonic() - t0
    assert job.proc.returncode == 1
    lines = [ln for ln in job.stderr.splitlines() if ln.startswith("vpcframe: error:")]
    assert len(lines) == 1 and "tracking.uri=http://***@127.0.0.1:" in lines[0], job.stderr
    assert "unreachable" in lines[0] and "Traceback" not in job.stderr
    assert "[1/7] load sessions" not in job.stdout  # no data was loaded
    assert not (tmp_path / "cache" / "synthetic").exists()
    assert SECRET not in job.stdout + job.stderr
    assert elapsed < 90, elapsed  # MLflow's own retries took ~4.5 minutes


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    srv = MlflowServer(tmp_path_factory.mktemp("mlflow-server")).start()
    yield srv
    srv.stop()


def _texts_under(folder):
    for path in sorted(folder.rglob("*")):
        if path.is_file() and path.suffix not in (".npy", ".ckpt", ".png", ".db"):
            yield path, path.read_text(errors="replace")


def test_credentials_in_tracking_uri_never_written_or_printed(tmp_path, server):
    uri = server.url.replace("http://", f"http://vpcuser:{SECRET}@")
    outputs = tmp_path / "outputs"
    job = run([*TINY, *QUICK_FIT, f"tracking.uri={uri}"], outputs, tmp_path / "cache", timeout=600)
    assert job.proc.returncode == 0, job.stderr[-3000:]
    assert SECRET not in job.stdout and SECRET not in job.stderr

    client = MlflowClient(server.url)
    (found,) = client.search_runs([client.get_experiment_by_name("vpcframe").experiment_id])
    assert found.info.status == "FINISHED"
    # tracking.* is not a param (issue #21: where runs go changes no result); the overrides tag
    # has the URI, redacted
    assert "tracking.uri" not in found.data.params
    assert f"tracking.uri=http://***@127.0.0.1:{server.port}" in found.data.tags["vpcframe.overrides"]
    for key, value in {**found.data.params, **found.data.tags}.items():
        assert SECRET not in value and "vpcuser" not in value, key
    config = client.download_artifacts(found.info.run_id, "config.yaml", str(tmp_path))
    assert SECRET not in open(config).read()

    (job_dir,) = job_dirs(outputs)
    seen = []
    for path, text in _texts_under(job_dir):
        seen.append(path.relative_to(job_dir).as_posix())
        assert SECRET not in text, path
    assert {".hydra/config.yaml", ".hydra/overrides.yaml", ".hydra/hydra.yaml", "config.yaml",
            "vpcframe.log"} <= set(seen)


def test_credentials_never_written_by_a_sweep_multirun_yaml_included(tmp_path, server):
    """A sweep writes the overrides a second time, in its folder's ``multirun.yaml``, and logs
    a parent run: neither keeps the password."""
    uri = server.url.replace("http://", f"http://vpcuser:{SECRET}@")
    outputs = tmp_path / "outputs"
    job = run(["-m", *TINY, *QUICK_FIT, f"tracking.uri={uri}", "tracking.experiment=sweep-secret",
               "seed=0"], outputs, tmp_path / "cache", timeout=600)
    assert job.proc.returncode == 0, job.stderr[-3000:]
    assert SECRET not in job.stdout and SECRET not in job.stderr

    (multirun,) = outputs.rglob("multirun.yaml")
    assert "tracking.uri=http://***@127.0.0.1:" in multirun.read_text()
    for path, text in _texts_under(outputs):
        assert SECRET not in text, path
    client = MlflowClient(server.url)
    runs = client.search_runs([client.get_experiment_by_name("sweep-secret").experiment_id])
    assert len(runs) == 2 and {r.info.status for r in runs} == {"FINISHED"}
    for found in runs:
        for key, value in {**found.data.params, **found.data.tags}.items():
            assert SECRET not in value, key
