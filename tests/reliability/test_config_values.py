"""Bad values that used to surface late: ``seed=-1`` (numpy's message after the run was
created), a metric plugin returning a string (the whole run lost after training), a
``paths.outputs`` that is not a plain path (the SQLite store written outside it)."""

from __future__ import annotations

import json

import pytest
from mlflow.tracking import MlflowClient
from reliability_helpers import TINY, env_without_tracking, job_dirs, only_run, run

from tests.conftest import write_plugin_dist
from vpcframe.config.resolvers import sqlite_path
from vpcframe.config.store import register_configs
from vpcframe.tracking.mlflow_run import default_artifact_location
from vpcframe.tracking.store import prepare_store


def compose_config(overrides: list[str]):
    from hydra import compose, initialize_config_module

    register_configs()
    with initialize_config_module(version_base="1.3", config_module="vpcframe.conf"):
        return compose(config_name="config", overrides=overrides)


FAST = [*TINY, "extractor=colorhist", "plots.enabled=false"]


def _error_lines(stderr: str) -> list[str]:
    return [ln for ln in stderr.splitlines() if ln.startswith("vpcframe: error:")]


@pytest.mark.slow
def test_negative_seed_is_one_line_before_any_run(tmp_path):
    outputs = tmp_path / "outputs"
    job = run([*FAST, "seed=-1"], outputs, tmp_path / "cache", timeout=300)
    assert job.proc.returncode == 1, job.stderr[-2000:]
    assert _error_lines(job.stderr) == [
        "vpcframe: error: seed must be an integer in [0, 2**32 - 1 = 4294967295], got -1"], job.stderr
    assert "Traceback" not in job.stderr and "[1/7]" not in job.stdout
    client = MlflowClient(f"sqlite:///{outputs}/mlflow.db")
    exp = client.get_experiment_by_name("vpcframe")
    assert exp is None or not client.search_runs([exp.experiment_id])


STRING_METRIC = '''\
from dataclasses import dataclass
from vpcframe.plugins.contracts import Metric, MetricConfig


@dataclass
class WordyConfig(MetricConfig):
    pass


class Wordy(Metric):
    config_class = WordyConfig

    def compute(self, ctx):
        return {"wordy_count": float(len(ctx.gt_labels)), "wordy_text": "hello"}
'''


@pytest.mark.slow
def test_metric_returning_a_string_is_named_and_the_other_metrics_kept(tmp_path):
    site = write_plugin_dist(tmp_path / "site", "vpc-wordy", "0.2",
                             {"vpcframe.metrics": {"wordy": "vpc_wordy:Wordy"}},
                             {"vpc_wordy": STRING_METRIC})
    env = env_without_tracking()
    env["PYTHONPATH"] = f"{site}:{env.get('PYTHONPATH', '')}"
    outputs = tmp_path / "outputs"
    job = run([*FAST, "metrics=[sr,counts,wordy]"], outputs, tmp_path / "cache", env=env,
              timeout=600)
    assert job.proc.returncode == 0, job.stderr[-3000:]
    text = job.stdout + job.stderr
    warnings = [ln for ln in text.splitlines() if "not a number" in ln]
    assert len(warnings) == 1, text[-3000:]
    assert "'wordy' (vpc-wordy==0.2)" in warnings[0] and "test/wordy_text" in warnings[0]
    assert "hello" in warnings[0] and "Traceback" not in text
    found = only_run(f"sqlite:///{outputs}/mlflow.db")
    assert found.info.status == "FINISHED"
    logged = found.data.metrics
    assert "test/wordy_text" not in logged
    assert logged["test/wordy_count"] > 0 and "test/sr_top5" in logged and "test/n_valid" in logged
    (job_dir,) = job_dirs(outputs)
    saved = json.loads((job_dir / "metrics.json").read_text())
    assert "test/wordy_count" in json.dumps(saved) and "wordy_text" not in json.dumps(saved)


# One folder name holding every character a URI treats specially.
AWKWARD = "a?b %20c#d"


@pytest.mark.slow
def test_default_store_lands_inside_an_outputs_folder_with_uri_characters(tmp_path):
    outputs = tmp_path / AWKWARD / "out%41x"
    cfg = compose_config([*FAST, f"paths.outputs='{outputs}'"])
    uri = str(cfg.tracking.uri)
    assert sqlite_path(uri) == outputs / "mlflow.db"
    prepare_store(uri, "vpcframe", default_artifact_location(uri, "vpcframe"))
    assert (outputs / "mlflow.db").is_file()
    # Nothing written beside or outside the folder (no `a` file, no `a?b %20c` sibling).
    assert sorted(p.name for p in tmp_path.iterdir()) == [AWKWARD]
    client = MlflowClient(uri)
    exp = client.get_experiment_by_name("vpcframe")
    assert exp.artifact_location.startswith("file://")
    run_ = client.create_run(exp.experiment_id)
    client.log_metric(run_.info.run_id, "m", 1.5)
    assert MlflowClient(uri).get_run(run_.info.run_id).data.metrics == {"m": 1.5}
