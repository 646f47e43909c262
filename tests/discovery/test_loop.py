"""The loop over the real stages on a small session: rounds, descriptors from the previous
round's checkpoint, warm start, determinism."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from vpcframe.config.schema import DataConfig, DiscoveryConfig, GroundTruthConfig, ModelConfig, TrainerConfig
from vpcframe.discovery.descriptors import backbone_state
from vpcframe.discovery.loop import RoundInputs, initial_classifier, run_rounds
from vpcframe.features.cache import compute_descriptors
from vpcframe.plugins.registry import get_registry
from vpcframe.stages.labelling import match_test_images

from .conftest import line_session


class Recorder:
    def __init__(self):
        self.calls: list[tuple[str, int]] = []

    def partitioned(self, index, partition, truth, descriptors):
        self.calls.append(("partitioned", index))

    def evaluated(self, result):
        self.calls.append(("evaluated", result.index))


def make_inputs(extractor, job_dir: Path, cache: Path, rounds: int, warm_start: bool = False):
    registry = get_registry()
    strategy = registry.create("strategy", OmegaConf.create(
        {"name": "location_appearance", "K": 4, "n_appearance": 2, "min_class_size": 2}))
    metrics = {name: registry.create("metric", OmegaConf.create({"name": name}))
               for name in ("sr", "localization")}
    train, test = line_session(48, 0, "train"), line_session(20, 1, "test")
    return RoundInputs(
        strategy=strategy, extractor=extractor, metrics=metrics, train=train, test=test,
        match=match_test_images(train.poses, test.poses, GroundTruthConfig()),
        data=DataConfig(batch_size=16, eval_batch_size=32, augment=False),
        model=ModelConfig(lr=1e-2), trainer=TrainerConfig(max_epochs=1, enable_progress_bar=False),
        discovery=DiscoveryConfig(rounds=rounds, warm_start=warm_start), seed=3,
        cache_dir=cache, job_dir=job_dir)


def test_initial_classifier_starts_from_pretrained_or_the_checkpoint(tmp_path, small_extractor):
    inputs = make_inputs(small_extractor, tmp_path, tmp_path / "cache", rounds=2)
    fresh = initial_classifier(inputs, 5)
    pretrained, _ = small_extractor.build_backbone()
    changed = {k: v.clone() for k, v in pretrained.state_dict().items()}
    changed["_conv_stem.weight"] += 1.0
    torch.save({"state_dict": {f"backbone.{k}": v for k, v in changed.items()}}, tmp_path / "c.ckpt")
    warm = initial_classifier(inputs, 5, tmp_path / "c.ckpt")
    assert torch.equal(fresh.backbone._conv_stem.weight, pretrained._conv_stem.weight)
    assert torch.equal(warm.backbone._conv_stem.weight, changed["_conv_stem.weight"])
    assert warm.head.out_features == 5
    with pytest.raises(RuntimeError, match="no checkpoint"):
        initial_classifier(inputs, 5, tmp_path / "absent.ckpt")


@pytest.mark.slow
def test_two_rounds_repartition_with_round_one_checkpoint_deterministically(tmp_path,
                                                                            small_extractor):
    cache = tmp_path / "cache"
    inputs = make_inputs(small_extractor, tmp_path / "job1", cache, rounds=2, warm_start=True)
    pretrained = compute_descriptors(small_extractor, inputs.train, cache, progress=False)
    hooks = Recorder()
    results = run_rounds(inputs, pretrained, hooks)
    assert [r.index for r in results] == [1, 2]
    assert hooks.calls == [("partitioned", 1), ("evaluated", 1), ("partitioned", 2),
                           ("evaluated", 2)]
    first, second = results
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
        direct = model.eval()(small_extractor.preprocess(torch.from_numpy(inputs.train.images)))
    np.testing.assert_allclose(round2, direct.numpy(), rtol=1e-4, atol=1e-4)
    for r in results:
        assert set(r.metrics) >= {"test/sr_top1", "test/sr_top5", "test/loc_median_m"}
        assert r.ctx.logits.shape == (20, r.partition.n_classes)

    again = run_rounds(make_inputs(small_extractor, tmp_path / "job2", cache, rounds=2,
                                   warm_start=True), pretrained, Recorder())
    for a, b in zip(results, again):
        np.testing.assert_array_equal(a.partition.labels, b.partition.labels)
        assert a.metrics == b.metrics
