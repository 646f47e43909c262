"""Credentials MLflow reads from the environment, pulled into a config by interpolation
(``${oc.env:MLFLOW_TRACKING_PASSWORD}``): masked in the run name, params, tags, the stored
``config.yaml``, the job folder, stdout and stderr (real processes, the store read back)."""

from __future__ import annotations

import re

import mlflow.environment_variables as mlflow_env
import pytest
from mlflow.tracking import MlflowClient
from reliability_helpers import TINY, env_without_tracking, job_dirs, only_run, run

from vpcframe.tracking.redact import CREDENTIAL_ENV_VARS, env_secrets

SECRET = "s3cr3t-Pa55w0rd-9f27"
FAST = [*TINY, "extractor=colorhist", "plots.enabled=false"]


def test_every_mlflow_credential_variable_is_masked():
    """Each variable of mlflow/environment_variables.py whose name says it holds a password,
    token or secret key is in the list (a new MLflow that adds one fails here)."""
    secret_like = re.compile(r"(PASSWORD|TOKEN|SECRET_KEY|SECRET_ENCRYPTION_KEY)$")
    names = [name for name in dir(mlflow_env) if name.startswith("MLFLOW_")
             and secret_like.search(name)]
    assert names and set(names) <= set(CREDENTIAL_ENV_VARS), sorted(set(names) - set(CREDENTIAL_ENV_VARS))
    env = {name: f"value-of-{name}" for name in [*CREDENTIAL_ENV_VARS, "AWS_NEW_SERVICE_TOKEN"]}
    # Not credentials: a user name, a flag whose name mentions a key, a path.
    env.update({"MLFLOW_TRACKING_USERNAME": "alice", "HOME": "/root",
                "MLFLOW_GATEWAY_RESOLVE_API_KEY_FROM_ENV": "true",
                "MLFLOW_MYSQL_SSL_KEY": "/etc/ssl/key.pem"})
    assert sorted(env_secrets(env)) == sorted(f"value-of-{n}" for n in
                                              [*CREDENTIAL_ENV_VARS, "AWS_NEW_SERVICE_TOKEN"])


def _everything_written(outputs, tmp_path, job) -> str:
    texts = [job.stdout, job.stderr]
    for path in outputs.rglob("*"):
        if path.is_file() and path.suffix in (".yaml", ".log", ".txt", ".json", ".csv", ""):
            texts.append(path.read_text(errors="replace"))
    return "\n".join(texts)


@pytest.mark.slow
def test_password_in_run_name_via_interpolation_is_masked_everywhere(tmp_path):
    env = env_without_tracking(MLFLOW_TRACKING_PASSWORD=SECRET)
    outputs = tmp_path / "outputs"
    job = run([*FAST, "tracking.run_name=run-${oc.env:MLFLOW_TRACKING_PASSWORD}"], outputs,
              tmp_path / "cache", env=env, timeout=600)
    assert job.proc.returncode == 0, job.stderr[-3000:]
    uri = f"sqlite:///{outputs}/mlflow.db"
    found = only_run(uri)
    assert found.info.run_name == "run-***"
    stored = [found.info.run_name, *found.data.tags.values(), *found.data.params.values()]
    assert not [v for v in stored if SECRET in v]
    config = MlflowClient(uri).download_artifacts(found.info.run_id, "config.yaml", str(tmp_path))
    text = open(config).read()
    assert "run-***" in text and SECRET not in text
    (job_dir,) = job_dirs(outputs)
    assert job_dir.is_dir()
    everything = _everything_written(outputs, tmp_path, job)
    assert "run-***" in everything and SECRET not in everything


@pytest.mark.slow
def test_password_in_a_bad_parameter_is_masked_on_stderr(tmp_path):
    env = env_without_tracking(MLFLOW_TRACKING_PASSWORD=SECRET)
    outputs = tmp_path / "outputs"
    job = run([*FAST, "strategy.K=${oc.env:MLFLOW_TRACKING_PASSWORD}"], outputs,
              tmp_path / "cache", env=env, timeout=300)
    assert job.proc.returncode == 1
    assert "strategy.K" in job.stderr and "***" in job.stderr, job.stderr[-2000:]
    assert SECRET not in _everything_written(outputs, tmp_path, job)
