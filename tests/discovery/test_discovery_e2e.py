"""``discovery.rounds`` through the ``vpcframe`` script on the tiny world, read back from MLflow."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
from mlflow.tracking import MlflowClient
from omegaconf import OmegaConf

from vpcframe.discovery.descriptors import FineTunedBackbone, backbone_state
from vpcframe.discovery.diagnostics import place_purity
from vpcframe.features.cache import compute_descriptors
from vpcframe.features.extract import extract_descriptors
from vpcframe.plugins.registry import get_registry
from vpcframe.testing import console_script
from vpcframe.types import Poses

pytestmark = pytest.mark.slow

VPCFRAME = console_script("vpcframe")
ARGS = ["dataset=synthetic", "dataset.preset=tiny", "trainer.max_epochs=1",
        "strategy=location_appearance", "discovery.rounds=2", "trainer.num_threads=1",
        "trainer.enable_progress_bar=false"]
HISTORY_KEYS = ("test/sr_top1", "test/sr_top5", "test/loc_median_m", "partition/n_classes")


def vpcframe(args: list[str], outputs: Path, cache: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}
    cmd = [VPCFRAME, *args, f"paths.outputs={outputs}", f"paths.cache={cache}"]
    return subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=1200,
                          cwd=outputs.parent)


def only_run(outputs: Path):
    client = MlflowClient(f"sqlite:///{outputs}/mlflow.db")
    exp = client.get_experiment_by_name("vpcframe")
    runs = client.search_runs([exp.experiment_id])
    assert len(runs) == 1
    return client, runs[0]


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory, shared_cache):
    """The same rounds=2 command twice (same seed, same cache)."""
    out = []
    for name in ("first", "second"):
        outputs = tmp_path_factory.mktemp(name) / "outputs"
        proc = vpcframe(ARGS, outputs, shared_cache)
        assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-5000:]
        out.append(outputs)
    return out


def test_two_rounds_are_logged_as_history_with_two_partitions(two_runs, tmp_path):
    client, run = only_run(two_runs[0])
    assert run.info.status == "FINISHED" and run.data.params["discovery.rounds"] == "2"
    assert run.data.params["discovery.warm_start"] == "False"
    for key in HISTORY_KEYS:
        history = client.get_metric_history(run.info.run_id, key)
        assert sorted(m.step for m in history) == [1, 2], key
        final = [m.value for m in history if m.step == 2][0]
        assert run.data.metrics[key] == pytest.approx(final), key  # final round, usual name
    ari = client.get_metric_history(run.info.run_id, "discovery/ari_prev")
    nmi = client.get_metric_history(run.info.run_id, "discovery/nmi_prev")
    assert [m.step for m in ari] == [2] and [m.step for m in nmi] == [2]
    assert -1 <= ari[0].value <= 1 and 0 <= nmi[0].value <= 1

    local = Path(client.download_artifacts(run.info.run_id, "", str(tmp_path / "dl")))
    tables = [pd.read_csv(local / "rounds" / str(r) / "partition.csv") for r in (1, 2)]
    for r, table in enumerate(tables, start=1):
        assert list(table.columns) == ["utime", "x", "y", "yaw", "label"]
        classes = [m.value for m in client.get_metric_history(run.info.run_id,
                                                              "partition/n_classes")
                   if m.step == r][0]
        assert table["label"].nunique() == classes
    assert pd.read_csv(local / "partition.csv").equals(tables[1])
    # Place purity of each round, as logged, is that of the round's partition.csv under the
    # run's ground-truth bounds; the descriptors' k-means purity is logged for both rounds.
    purity = {m.step: m.value for m in client.get_metric_history(run.info.run_id,
                                                                 "partition/place_purity")}
    for r, table in enumerate(tables, start=1):
        poses = Poses(table["utime"].to_numpy(np.int64), table[["x", "y"]].to_numpy(float),
                      table["yaw"].to_numpy(float))
        expected = place_purity(poses, table["label"].to_numpy(),
                                float(run.data.params["gt.max_distance_m"]),
                                float(run.data.params["gt.max_heading_deg"]))
        assert purity[r] == pytest.approx(expected["place_purity"], abs=1e-9), r
    features = client.get_metric_history(run.info.run_id, "discovery/feature_place_purity")
    assert sorted(m.step for m in features) == [1, 2]
    assert all(0 <= m.value <= 1 for m in features)
    assert (local / "plots" / "discovery.png").stat().st_size > 5000
    assert len(pd.read_csv(local / "discovery.csv")) == 2


def test_round_two_descriptors_come_from_round_one_checkpoint(two_runs, shared_cache):
    client, run = only_run(two_runs[0])
    job_dir = Path(run.data.tags["vpcframe.output_dir"])
    record = json.loads((job_dir / "rounds" / "2" / "descriptors.json").read_text())
    checkpoint = Path(record["checkpoint"])
    assert checkpoint.parent == job_dir / "rounds" / "1" / "checkpoints" and checkpoint.exists()
    round2 = np.load(record["cache_file"])

    registry = get_registry()
    extractor = registry.create("extractor", OmegaConf.create({"name": "efficientnet_lite0"}))
    dataset = registry.create("dataset", OmegaConf.create({"name": "synthetic", "preset": "tiny"}))
    train = dataset.load(image_size=extractor.input_size, cache_dir=shared_cache).train
    pretrained = compute_descriptors(extractor, train, shared_cache, progress=False)
    assert round2.shape == pretrained.shape
    assert not np.allclose(round2, pretrained, atol=1e-3)
    state = backbone_state(checkpoint)
    direct = extract_descriptors(FineTunedBackbone(extractor, state), train.images,
                                 progress=False, device="cpu")
    np.testing.assert_allclose(round2, direct, rtol=1e-4, atol=1e-4)
    # and it is not the round-2 network's
    other = backbone_state(job_dir / "rounds" / "2" / "checkpoints" / checkpoint.name)
    assert any(not torch.equal(state[k], other[k]) for k in state)


def test_same_seed_twice_gives_identical_partitions_and_metrics(two_runs):
    runs = [only_run(outputs) for outputs in two_runs]
    jobs = [Path(run.data.tags["vpcframe.output_dir"]) for _, run in runs]
    for r in (1, 2):
        a, b = (pd.read_csv(job / "rounds" / str(r) / "partition.csv") for job in jobs)
        assert a.equals(b), r
    histories = [{key: sorted((m.step, m.value) for m in client.get_metric_history(
        run.info.run_id, key)) for key in HISTORY_KEYS + ("test/loss",)} for client, run in runs]
    assert histories[0] == histories[1]


def test_strategy_without_features_and_two_rounds_fails_before_loading(tmp_path):
    outputs, cache = tmp_path / "outputs", tmp_path / "cache"
    proc = vpcframe(["dataset=synthetic", "dataset.preset=tiny", "strategy=location",
                     "discovery.rounds=2"], outputs, cache)
    assert proc.returncode != 0
    assert "discovery.rounds=2" in proc.stderr and "'location'" in proc.stderr
    assert not cache.exists()  # no world generated, no image or feature loaded
    assert not (outputs / "mlflow.db").exists()
