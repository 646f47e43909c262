"""The pipeline's rounds loop over the real stages on a small session: rounds, descriptors from
the previous round's checkpoint, warm start, determinism."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from vpcframe.config.run import RunConfig
from vpcframe.config.schema import (
    DataConfig,
    DiscoveryConfig,
    ModelConfig,
    PathsConfig,
    PlotsConfig,
    RootConfig,
    TrainerConfig,
)
from vpcframe.discovery.descriptors import backbone_state
from vpcframe.discovery.diagnostics import place_purity
from vpcframe.features.cache import compute_descriptors
from vpcframe.pipeline import initial_classifier, run_rounds
from vpcframe.plugins.registry import get_registry
from vpcframe.tracking.recorder import RunRecorder
from vpcframe.types import SessionPair

from .conftest import line_session


class Recorder(RunRecorder):
    """The files-only recorder, noting the order of the calls."""

    def __init__(self, job_dir: Path, rounds: int):
        super().__init__(job_dir, None, PlotsConfig(enabled=False), rounds)
        self.calls: list[tuple[str, int]] = []
        self.diagnostics: list[dict | None] = []

    def partitioned(self, index, partition, truth, descriptors, diagnostics=None):
        self.calls.append(("partitioned", index))
        self.diagnostics.append(diagnostics)
        super().partitioned(index, partition, truth, descriptors, diagnostics)

    def evaluated(self, result):
        self.calls.append(("evaluated", result.index))
        super().evaluated(result)


def make_inputs(extractor, job_dir: Path, cache: Path, rounds: int, warm_start: bool = False):
    """The run object, the sessions and a recorder of a small run."""
    registry = get_registry()
    strategy = registry.create("strategy", OmegaConf.create(
        {"name": "location_appearance", "K": 4, "n_appearance": 2, "min_class_size": 2}))
    metrics = {name: registry.create("metric", OmegaConf.create({"name": name}))
               for name in ("sr", "localization")}
    sessions = SessionPair(line_session(48, 0, "train"), line_session(20, 1, "test"))
    config = RootConfig(
        seed=3, paths=PathsConfig(outputs=str(job_dir), cache=str(cache)),
        data=DataConfig(batch_size=16, eval_batch_size=32, augment=False),
        model=ModelConfig(lr=1e-2), trainer=TrainerConfig(max_epochs=1, enable_progress_bar=False),
        discovery=DiscoveryConfig(rounds=rounds, warm_start=warm_start))
    config.freeze()
    run = RunConfig(config=config, dataset=None, strategy=strategy, extractor=extractor,
                    metrics=metrics, resolved={})
    recorder = Recorder(job_dir, rounds)
    recorder.sessions_loaded(sessions.train, {})
    return run, sessions, recorder


def test_initial_classifier_starts_from_pretrained_or_the_checkpoint(tmp_path, small_extractor):
    run, _, _ = make_inputs(small_extractor, tmp_path, tmp_path / "cache", rounds=2)
    fresh = initial_classifier(run, 5)
    pretrained, _ = small_extractor.build_backbone()
    changed = {k: v.clone() for k, v in pretrained.state_dict().items()}
    changed["_conv_stem.weight"] += 1.0
    torch.save({"state_dict": {f"backbone.{k}": v for k, v in changed.items()}}, tmp_path / "c.ckpt")
    warm = initial_classifier(run, 5, tmp_path / "c.ckpt")
    assert torch.equal(fresh.backbone._conv_stem.weight, pretrained._conv_stem.weight)
    assert torch.equal(warm.backbone._conv_stem.weight, changed["_conv_stem.weight"])
    assert warm.head.out_features == 5
    with pytest.raises(RuntimeError, match="no checkpoint"):
        initial_classifier(run, 5, tmp_path / "absent.ckpt")


@pytest.mark.slow
def test_two_rounds_repartition_with_round_one_checkpoint_deterministically(tmp_path,
                                                                            small_extractor):
    cache = tmp_path / "cache"
    run, sessions, hooks = make_inputs(small_extractor, tmp_path / "job1", cache, rounds=2,
                                       warm_start=True)
    pretrained = compute_descriptors(small_extractor, sessions.train, cache, progress=False)
    results = run_rounds(run, sessions, pretrained, hooks)
    assert [r.index for r in results] == [1, 2]
    assert hooks.calls == [("partitioned", 1), ("evaluated", 1), ("partitioned", 2),
                           ("evaluated", 2)]
    first, second = results
    for r, logged in zip(results, hooks.diagnostics):  # each round's own partition, measured
        expected = place_purity(sessions.train.poses, r.partition.labels,
                                run.config.gt.max_distance_m, run.config.gt.max_heading_deg)
        assert logged["partition/place_purity"] == expected["place_purity"]
        assert 0.0 <= logged["discovery/feature_place_purity"] <= 1.0
    assert first.descriptors is None
    assert Path(second.descriptors["checkpoint"]) == first.fit.checkpoint
    assert first.fit.checkpoint.is_relative_to(tmp_path / "job1" / "rounds" / "1")
    assert second.fit.checkpoint.is_relative_to(tmp_path / "job1" / "rounds" / "2")
    round2 = np.load(second.descriptors["cache_file"])
    assert round2.shape == pretrained.shape and not np.allclose(round2, pretrained, atol=1e-3)
    state = backbone_state(first.fit.checkpoint)
    model, _ = small_extractor.build_backbone()
    model.load_state_dict(state)
    with torch.no_grad():
        direct = model.eval()(small_extractor.preprocess(torch.from_numpy(sessions.train.images)))
    np.testing.assert_allclose(round2, direct.numpy(), rtol=1e-4, atol=1e-4)
    for r in results:
        assert set(r.metrics) >= {"test/sr_top1", "test/sr_top5", "test/loc_median_m"}
        assert r.ctx.logits.shape == (20, r.partition.n_classes)

    run2, sessions2, hooks2 = make_inputs(small_extractor, tmp_path / "job2", cache, rounds=2,
                                          warm_start=True)
    again = run_rounds(run2, sessions2, pretrained, hooks2)
    for a, b in zip(results, again):
        np.testing.assert_array_equal(a.partition.labels, b.partition.labels)
        assert a.metrics == b.metrics
