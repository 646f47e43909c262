"""What a user sees when a job fails: one line for a bad input, the traceback only with
HYDRA_FULL_ERROR=1; a crash (a plugin that raises) ends the run FAILED and marks the folder."""

from __future__ import annotations

import pytest
from mlflow.tracking import MlflowClient
from reliability_helpers import TINY, env_without_tracking, job_dirs, only_run, run

from tests.conftest import write_plugin_dist
from tests.plugin_sources import strategy_module

pytestmark = pytest.mark.slow


def _error_lines(stderr: str) -> list[str]:
    return [ln for ln in stderr.splitlines() if ln.startswith("vpcframe: error:")]


def test_validation_error_is_one_line_naming_the_key(tmp_path):
    outputs = tmp_path / "outputs"
    job = run([*TINY, "strategy.K=0"], outputs, tmp_path / "cache", timeout=300)
    assert job.proc.returncode == 1
    lines = _error_lines(job.stderr)
    assert lines == ["vpcframe: error: strategy.K must be an integer >= 1, got 0"], job.stderr
    # Nothing else: no Hydra "Error executing job" line, no HYDRA_FULL_ERROR hint.
    assert [ln for ln in job.stderr.splitlines() if ln.strip()] == lines, job.stderr
    assert "Traceback" not in job.stderr and 'File "' not in job.stderr, job.stderr
    # Checked before the run exists: no run in the store.
    client = MlflowClient(f"sqlite:///{outputs}/mlflow.db")
    exp = client.get_experiment_by_name("vpcframe")
    assert exp is None or not client.search_runs([exp.experiment_id])


def test_missing_pretrained_weights_are_one_line_saying_how_to_supply_them(tmp_path):
    """extractor=alexnet offline (an empty torch hub cache, downloads off): the job stops before
    any work with the weights error's one line, not a traceback."""
    env = env_without_tracking(TORCH_HOME=str(tmp_path / "torch_home"))
    outputs = tmp_path / "outputs"
    job = run([*TINY, "extractor=alexnet", "extractor.download=false"], outputs, tmp_path / "cache",
              env=env, timeout=300)
    assert job.proc.returncode == 1
    lines = _error_lines(job.stderr)
    assert len(lines) == 1 and lines[0].startswith(
        "vpcframe: error: ImageNet weights alexnet-owt-7be5be79.pth are not available"), job.stderr
    assert "extractor.weights_path=" in lines[0] and "downloads are disabled" in lines[0]
    assert "Traceback" not in job.stderr and 'File "' not in job.stderr, job.stderr
    client = MlflowClient(f"sqlite:///{outputs}/mlflow.db")
    exp = client.get_experiment_by_name("vpcframe")
    assert exp is None or not client.search_runs([exp.experiment_id])  # checked before the run


def test_an_unreadable_weights_file_ends_the_run_failed_with_one_line(tmp_path):
    """extractor.weights_path found at validation but not a state dict: the plugin fails where
    it builds the network, mid-run; the terminal gets its one line (plugin, call, file), the
    run ends FAILED with the traceback as error.txt."""
    junk = tmp_path / "junk.pth"
    junk.write_bytes(b"not a checkpoint")
    outputs = tmp_path / "outputs"
    job = run([*TINY, "extractor=resnet18", "extractor.weights=path", f"extractor.weights_path={junk}"],
              outputs, tmp_path / "cache", env=env_without_tracking(), timeout=300)
    assert job.proc.returncode == 1
    lines = _error_lines(job.stderr)
    assert len(lines) == 1 and "extractor plugin 'resnet18'" in lines[0], job.stderr
    assert f"extractor.weights_path: cannot read '{junk}'" in lines[0] and "Traceback" not in job.stderr
    found = only_run(f"sqlite:///{outputs}/mlflow.db")
    assert found.info.status == "FAILED"
    client = MlflowClient(f"sqlite:///{outputs}/mlflow.db")
    assert "error.txt" in [a.path for a in client.list_artifacts(found.info.run_id)]


def test_a_gpu_trainer_without_a_gpu_is_one_line_before_training(tmp_path):
    """trainer=gpu where torch sees no CUDA device: one line naming the key once torch is
    loaded (after the sessions, before features and training), not Lightning's traceback."""
    import torch

    if torch.cuda.is_available():
        pytest.skip("this machine has a CUDA device")
    outputs = tmp_path / "outputs"
    job = run([*TINY, "trainer=gpu"], outputs, tmp_path / "cache", env=env_without_tracking(),
              timeout=300)
    assert job.proc.returncode == 1
    lines = _error_lines(job.stderr)
    assert lines == ["vpcframe: error: trainer.accelerator=gpu: torch sees no CUDA device on this "
                     "machine (torch.cuda.is_available() is False); use trainer=cpu, or "
                     "trainer.accelerator=auto"], job.stderr
    printed = job.stdout + job.stderr
    assert "[1/7] load sessions" in printed and "[2/7]" not in printed and "Traceback" not in printed
    assert only_run(f"sqlite:///{outputs}/mlflow.db").info.status == "FAILED"


def test_ranks_that_would_rerun_the_job_are_refused_in_one_line(tmp_path):
    """trainer.devices=2 with Lightning's default strategy would start rank 1 by running the
    whole command again (a second MLflow run, the same job folder): refused before any work."""
    outputs = tmp_path / "outputs"
    job = run([*TINY, "trainer.devices=2"], outputs, tmp_path / "cache", timeout=300)
    assert job.proc.returncode == 1
    lines = _error_lines(job.stderr)
    assert len(lines) == 1 and lines[0].startswith(
        "vpcframe: error: trainer.strategy=auto with trainer.devices=2 starts ranks 1..N-1 by "
        "running the whole vpcframe command again"), job.stderr
    assert "trainer.strategy=ddp_spawn" in lines[0] and "Traceback" not in job.stderr
    client = MlflowClient(f"sqlite:///{outputs}/mlflow.db")
    exp = client.get_experiment_by_name("vpcframe")
    assert exp is None or not client.search_runs([exp.experiment_id])


def test_validation_error_traceback_with_hydra_full_error(tmp_path):
    env = env_without_tracking(HYDRA_FULL_ERROR="1")
    job = run([*TINY, "strategy.K=0"], tmp_path / "outputs", tmp_path / "cache", env=env,
              timeout=300)
    assert job.proc.returncode == 1
    assert "Traceback" in job.stderr and "strategy.K must be an integer >= 1" in job.stderr


RAISING_PLUGIN = strategy_module("BoomStrategy", 'raise RuntimeError("boom: the plugin failed on purpose")',
                                 fields="K: int = 5", attributes="needs_features = False",
                                 config="BoomConfig")


def test_plugin_that_raises_ends_run_failed_with_traceback(tmp_path):
    site = write_plugin_dist(tmp_path / "site", "vpc-boom", "0.1",
                             {"vpcframe.strategies": {"boom": "vpc_boom:BoomStrategy"}},
                             {"vpc_boom": RAISING_PLUGIN})
    env = env_without_tracking()
    env["PYTHONPATH"] = f"{site}:{env.get('PYTHONPATH', '')}"
    outputs = tmp_path / "outputs"
    job = run([*TINY, "strategy=boom"], outputs, tmp_path / "cache", env=env, timeout=300)
    assert job.proc.returncode == 1, job.stderr[-3000:]
    # A crash keeps its traceback on the terminal (it is a bug to report, not a bad input).
    assert "Traceback" in job.stderr and "boom: the plugin failed on purpose" in job.stderr
    uri = f"sqlite:///{outputs}/mlflow.db"
    found = only_run(uri)
    assert found.info.status == "FAILED" and found.info.end_time is not None
    client = MlflowClient(uri)
    error = client.download_artifacts(found.info.run_id, "error.txt", str(tmp_path))
    assert "boom: the plugin failed on purpose" in open(error).read()
    (job_dir,) = job_dirs(outputs)
    assert "boom: the plugin failed on purpose" in (job_dir / "FAILED").read_text()
    assert not (job_dir / "INTERRUPTED").exists()
