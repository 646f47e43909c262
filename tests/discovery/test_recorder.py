"""What the recorder writes per round: partition agreement, files, MLflow history read back,
the plot."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from mlflow.tracking import MlflowClient
from PIL import Image

from vpcframe.config.schema import PlotsConfig
from vpcframe.plots.discovery import plot_discovery
from vpcframe.stages.labelling import label_test_images
from vpcframe.stages.partition import Partition
from vpcframe.strategies.stats import partition_stats
from vpcframe.tracking.mlflow_run import start_job_run
from vpcframe.tracking.recorder import RunRecorder, partition_agreement
from vpcframe.types import Poses, Session


def test_agreement_is_one_for_relabelled_partitions_and_low_for_unrelated():
    rng = np.random.default_rng(0)
    a = np.repeat(np.arange(20), 10)
    same = partition_agreement(a, (a * 7 + 3) % 20)  # the same classes under other numbers
    assert same["discovery/ari_prev"] == pytest.approx(1.0)
    assert same["discovery/nmi_prev"] == pytest.approx(1.0)
    other = partition_agreement(a, rng.permutation(a))
    assert abs(other["discovery/ari_prev"]) < 0.05 and other["discovery/nmi_prev"] < 0.5


def session(n: int = 30) -> Session:
    poses = Poses(utime=np.arange(n, dtype=np.int64) * 200_000,
                  xy=np.stack([np.arange(n, dtype=float), np.zeros(n)], axis=1), yaw=np.zeros(n))
    return Session("s", poses, np.zeros((n, 8, 8, 3), np.uint8), "fp")


def partition(labels: np.ndarray) -> Partition:
    return Partition(labels=labels, class_sizes=np.bincount(labels), stats=partition_stats(labels))


class Result:
    def __init__(self, index: int, metrics: dict[str, float]):
        self.index, self.metrics = index, metrics


def run_tracker(rounds: int, tmp_path, with_run: bool = True):
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    run = start_job_run(uri, "t", "r") if with_run else None
    train = session()
    tracker = RunRecorder(tmp_path / "job", run, PlotsConfig(enabled=True), rounds, title="x")
    tracker.sessions_loaded(train, {})
    labels = [np.repeat(np.arange(3), 10), np.repeat(np.arange(5), 6), np.repeat(np.arange(6), 5)]
    match = np.arange(0, 30, 3)
    for r in range(1, rounds + 1):
        p = partition(labels[r - 1])
        tracker.partitioned(r, p, label_test_images(match, p.labels),
                            {"checkpoint": f"round{r - 1}.ckpt"} if r > 1 else None)
        tracker.evaluated(Result(r, {"test/sr_top1": 0.1 * r, "test/sr_top5": 0.2 * r,
                                     "test/loc_median_m": 10.0 / r}))
    if rounds > 1:  # at the end of the run (RunRecorder.finished)
        tracker._discovery_history(tracker.history)
    if run is not None:
        run.end("FINISHED")
    return MlflowClient(uri), run, tmp_path / "job"


def test_rounds_are_metric_history_with_the_final_round_under_the_usual_names(tmp_path):
    client, run, job = run_tracker(3, tmp_path)
    history = client.get_metric_history(run.run_id, "test/sr_top5")
    assert sorted((m.step, round(m.value, 6)) for m in history) == [(1, 0.2), (2, 0.4), (3, 0.6)]
    assert [m.value for m in client.get_metric_history(run.run_id, "partition/n_classes")] \
        == [3, 5, 6]
    assert sorted(m.step for m in client.get_metric_history(run.run_id, "discovery/ari_prev")) \
        == [2, 3]
    latest = client.get_run(run.run_id).data.metrics
    assert latest["test/sr_top5"] == pytest.approx(0.6) and latest["partition/n_classes"] == 6
    artifacts = {f.path for f in client.list_artifacts(run.run_id)}
    assert {"rounds", "partition.csv", "discovery.csv", "plots"} <= artifacts
    for r in (1, 2, 3):
        table = pd.read_csv(job / "rounds" / str(r) / "partition.csv")
        assert table["label"].nunique() == [3, 5, 6][r - 1]
    assert (job / "rounds/2/descriptors.json").exists()
    final = pd.read_csv(job / "partition.csv")
    assert final.equals(pd.read_csv(job / "rounds/3/partition.csv"))
    plot_files = {f.path for f in client.list_artifacts(run.run_id, "plots")}
    assert {"plots/discovery.png", "plots/partition_map.png"} <= plot_files
    table = pd.read_csv(job / "discovery.csv")
    assert list(table["round"]) == [1, 2, 3] and np.isnan(table["discovery/ari_prev"][0])


def test_one_round_logs_like_the_single_experiment(tmp_path):
    client, run, job = run_tracker(1, tmp_path)
    history = client.get_metric_history(run.run_id, "test/sr_top5")
    assert [(m.step, m.value) for m in history] == [(0, pytest.approx(0.2))]
    assert not (job / "rounds").exists() and not (job / "discovery.csv").exists()
    keys = client.get_run(run.run_id).data.metrics
    assert not any(k.startswith("discovery/") for k in keys)
    assert {f.path for f in client.list_artifacts(run.run_id, "plots")} == {"plots/partition_map.png"}


def test_discovery_plot_draws_every_round(tmp_path):
    table = pd.DataFrame({"round": [1, 2, 3], "test/sr_top1": [0.3, 0.35, 0.4],
                          "test/sr_top5": [0.5, 0.55, 0.6], "test/loc_median_m": [12.0, 10.0, 9.0],
                          "partition/n_classes": [50, 52, 51]})
    png = plot_discovery(table, tmp_path / "d.png", title="la")
    with Image.open(png) as image:
        assert image.size[0] > 300 and len(np.unique(np.asarray(image.convert("L")))) > 10
    with pytest.raises(ValueError, match="round"):
        plot_discovery(table.drop(columns="round"), tmp_path / "e.png")
