"""``run_experiment`` returns a typed result and records, through its recorder, only what
happens while it runs; the recorder's ``finished`` writes and logs the rest. Real configs
composed, real plugins, real training steps, a real MLflow SQLite store read back."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from mlflow.tracking import MlflowClient

from vpcframe.config.run import RunConfig, load_run
from vpcframe.pipeline import ExperimentResult, format_metrics, run_experiment
from vpcframe.serving.predictions import LOGITS_ARTIFACT, PREDICTIONS_ARTIFACT
from vpcframe.tracking import names
from vpcframe.tracking.mlflow_run import start_job_run
from vpcframe.tracking.recorder import RunRecorder, partition_metrics
from vpcframe.tracking.sweep_labels import session_tags

METRICS_FILE = names.METRICS_ARTIFACT

pytestmark = pytest.mark.slow

#: A quick experiment on the tiny world. ``bins`` gives the colour histogram a feature-cache key
#: no other test uses, so the descriptors of this file are computed here, not read back.
QUICK = ["dataset=synthetic", "dataset.preset=tiny", "extractor=colorhist", "extractor.bins=[5,3,3]",
         "trainer.max_epochs=1", "trainer.limit_train_batches=0.5", "trainer.enable_progress_bar=false",
         "plots.gallery_classes=4"]


class CountingExtractor:
    """Wraps a real extractor and counts descriptor-model builds (= extraction passes)."""

    def __init__(self, inner):
        self.inner, self.builds = inner, 0

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def build_descriptor_model(self):
        self.builds += 1
        return self.inner.build_descriptor_model()


def compose_parts(overrides: list[str], outputs: Path, cache: Path) -> RunConfig:
    from hydra import compose, initialize_config_module

    from vpcframe.config.store import register_configs
    from vpcframe.plugins.registry import get_registry

    register_configs(get_registry())
    with initialize_config_module(version_base="1.3", config_module="vpcframe.conf"):
        cfg = compose(config_name="config", overrides=[
            # the run's model is tested in tests/serving/
            *QUICK, "tracking.log_model=false", *overrides, f"paths.outputs={outputs}",
            f"paths.cache={cache}"])
    run = load_run(cfg)
    return dataclasses.replace(run, extractor=CountingExtractor(run.extractor))


def test_the_run_object_carries_typed_seed_paths_and_plots_and_is_frozen(tmp_path):
    parts = compose_parts(["seed=3", "plots.enabled=false"], tmp_path / "out", tmp_path / "cache")
    assert parts.seed == 3
    plots, paths = parts.config.plots, parts.config.paths
    assert (plots.enabled, plots.gallery_classes) == (False, 4)
    assert paths.outputs == str(tmp_path / "out") and paths.cache == str(tmp_path / "cache")
    default = compose_parts([f"paths.outputs={tmp_path / 'o2'}"], tmp_path / "o2", "${paths.outputs}/cache")
    assert default.config.paths.cache == f"{tmp_path / 'o2'}/cache"  # the interpolation resolved
    with pytest.raises(dataclasses.FrozenInstanceError):
        parts.strategy = None  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError, match="frozen"):
        parts.config.trainer.max_epochs = 5
    with pytest.raises(dataclasses.FrozenInstanceError):
        parts.config.seed = 5


def test_without_a_run_the_result_is_typed_and_nothing_is_logged(tmp_path, shared_cache, capsys,
                                                                  monkeypatch):
    monkeypatch.chdir(tmp_path)  # a stray ./mlruns would land here
    outputs = tmp_path / "outputs"
    parts = compose_parts(["strategy=location", "plots.enabled=false"], outputs, shared_cache)
    job = outputs / "job"
    job.mkdir(parents=True)
    recorder = RunRecorder.of(parts, job)
    result = run_experiment(parts, recorder)

    assert isinstance(result, ExperimentResult)
    assert result.features is None and parts.extractor.builds == 0  # location needs no features
    assert len(result.rounds) == 1 and result.final is result.rounds[0]
    final = result.final
    assert result.metrics == {**final.metrics, **partition_metrics(final.partition)}
    assert {"test/sr_top5", "test/loss", "partition/n_classes"} <= set(result.metrics)
    n, m = len(result.train), len(result.test)
    assert result.data_info["data/train_images"] == n and result.data_info["data/test_images"] == m
    assert result.ctx is final.ctx
    assert result.ctx.logits.shape == (m, final.partition.n_classes)
    assert result.ctx.gt_labels.shape == (m,) and final.partition.labels.shape == (n,)
    assert [row["round"] for row in result.history] == [1.0]
    assert result.seed == parts.seed and result.title == "location" and result.job_dir == job
    assert format_metrics(result.metrics) in capsys.readouterr().out

    # Nothing of the finished run yet, and no MLflow store anywhere.
    assert (job / names.PARTITION_ARTIFACT).exists()
    assert not (job / METRICS_FILE).exists() and not (job / names.PER_CLASS_ARTIFACT).exists()
    assert not list(tmp_path.rglob("*.db")) and not (tmp_path / "mlruns").exists()

    written = recorder.finished(result)
    assert written == [job / METRICS_FILE, job / names.PER_CLASS_ARTIFACT,
                       job / PREDICTIONS_ARTIFACT, job / LOGITS_ARTIFACT]  # no model: no tracking
    assert json.loads((job / METRICS_FILE).read_text()) == pytest.approx(result.metrics)
    table = pd.read_csv(job / names.PER_CLASS_ARTIFACT)
    assert len(table) == final.partition.n_classes
    assert not (job / "plots").exists()  # plots.enabled=false
    assert not list(tmp_path.rglob("*.db")) and not (tmp_path / "mlruns").exists()


def artifact_paths(client: MlflowClient, run_id: str, path: str | None = None) -> set[str]:
    out: set[str] = set()
    for item in client.list_artifacts(run_id, path):
        out |= artifact_paths(client, run_id, item.path) if item.is_dir else {item.path}
    return out


def test_with_a_run_the_rounds_log_as_they_go_and_finished_logs_the_rest(tmp_path, shared_cache):
    outputs = tmp_path / "outputs"
    parts = compose_parts(["strategy=location_appearance", "seed=1"], outputs, shared_cache)
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    job = outputs / "job"
    job.mkdir(parents=True)
    client = MlflowClient(uri)
    with start_job_run(uri, "pipeline", "r") as run:
        recorder = RunRecorder.of(parts, job, run)
        result = run_experiment(parts, recorder)
        assert parts.extractor.builds == 1  # location_appearance partitions with descriptors
        assert result.features.shape[0] == len(result.train) and result.features.dtype == np.float32

        live = client.get_run(run.run_id)
        assert live.info.status == "RUNNING"  # run_experiment does not end the run
        logged = live.data.metrics
        for key, value in result.metrics.items():
            assert logged[key] == pytest.approx(value, rel=1e-6), key
        tags = live.data.tags  # the data/* numbers are tags (#21)
        assert all(tags[k] == v for k, v in session_tags(result.data_info).items())
        assert any(k.startswith("train/") for k in logged) and any(k.startswith("val/") for k in logged)
        assert artifact_paths(client, run.run_id) == {names.PARTITION_ARTIFACT, names.PARTITION_MAP_ARTIFACT}

        written = recorder.finished(result)
    assert client.get_run(run.run_id).info.status == "FINISHED"

    pngs = {f"plots/{p.name}" for p in written if p.suffix == ".png"}
    assert pngs and all(p.is_file() for p in written)
    assert artifact_paths(client, run.run_id) == {
        names.PARTITION_ARTIFACT, names.PARTITION_MAP_ARTIFACT, METRICS_FILE,
        names.PER_CLASS_ARTIFACT, PREDICTIONS_ARTIFACT, LOGITS_ARTIFACT, *pngs}
    assert "plots/failure_gallery.png" in pngs
    local = Path(client.download_artifacts(run.run_id, METRICS_FILE, str(tmp_path / "dl")))
    recorded = json.loads(local.read_text())
    assert recorded == pytest.approx(result.metrics)
    # finished() logs no metric: every value reached the run during the rounds.
    assert set(client.get_run(run.run_id).data.metrics) == set(logged)


def test_a_k_above_the_number_of_images_fails_once_before_any_feature(tmp_path, monkeypatch):
    """The pipeline checks the strategy's inputs right after the sessions load, before the
    extractor runs; the strategy does not check them a second time."""
    from hydra import compose, initialize_config_module

    from tests.core.test_stages import PairDataset, straight_session
    from vpcframe.config.store import register_configs
    from vpcframe.plugins.registry import get_registry
    from vpcframe.strategies import base
    from vpcframe.types import SessionPair

    register_configs(get_registry())
    with initialize_config_module(version_base="1.3", config_module="vpcframe.conf"):
        cfg = compose(config_name="config", overrides=[
            "extractor=colorhist", "strategy=location_appearance", "strategy.K=25",
            "strategy.n_appearance=2", f"paths.outputs={tmp_path}", "plots.enabled=false"])
    parts = load_run(cfg)
    parts = dataclasses.replace(
        parts, dataset=PairDataset(SessionPair(straight_session("a", 20), straight_session("b", 5))),
        extractor=CountingExtractor(parts.extractor))
    checks = []
    rule = base.require_at_most_images
    monkeypatch.setattr(base, "require_at_most_images",
                        lambda *args: (checks.append(args), rule(*args)))
    with pytest.raises(ValueError) as info:
        run_experiment(parts, RunRecorder.of(parts, tmp_path / "job"))
    assert str(info.value) == "strategy.K must be <= the number of training images (20), got 25"
    assert parts.extractor.builds == 0 and checks == [("K", 25, 20)]
