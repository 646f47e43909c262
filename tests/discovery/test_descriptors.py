"""Descriptors of a checkpoint's backbone: same contract as the extractor's, cached by content."""

from __future__ import annotations

import numpy as np
import torch

from vpcframe.discovery.descriptors import (
    FineTunedBackbone,
    backbone_state,
    checkpoint_descriptors,
    state_hash,
)
from vpcframe.features.extract import extract_descriptors

from .conftest import line_session


def save_checkpoint(path, backbone: torch.nn.Module) -> None:
    """A checkpoint laid out like Lightning's for a PlaceClassifier (``state_dict`` with
    ``backbone.*`` and ``head.*``)."""
    state = {f"backbone.{k}": v for k, v in backbone.state_dict().items()}
    state["head.weight"] = torch.zeros(3, 1280)
    torch.save({"state_dict": state, "epoch": 0}, path)


def test_pretrained_backbone_gives_the_extractors_descriptors(small_extractor):
    session = line_session(12, 0, "a")
    backbone, dim = small_extractor.build_backbone()
    model = FineTunedBackbone(small_extractor, backbone.state_dict())
    assert model.descriptor_dim == dim == small_extractor.descriptor_dim
    ours = extract_descriptors(model, session.images, batch_size=5, progress=False, device="cpu")
    theirs = extract_descriptors(small_extractor, session.images, batch_size=5, progress=False,
                                 device="cpu")
    assert ours.shape == (12, dim) and ours.dtype == np.float32
    np.testing.assert_allclose(ours, theirs, rtol=1e-5, atol=1e-5)


def test_cache_is_keyed_by_the_backbone_content_not_the_file(tmp_path, small_extractor):
    session = line_session(10, 1, "b")
    backbone, _ = small_extractor.build_backbone()
    save_checkpoint(tmp_path / "one.ckpt", backbone)
    save_checkpoint(tmp_path / "two.ckpt", backbone)  # another file, the same weights
    with torch.no_grad():
        backbone._conv_stem.weight.mul_(1.5)
    save_checkpoint(tmp_path / "changed.ckpt", backbone)
    assert state_hash(backbone_state(tmp_path / "one.ckpt")) == \
        state_hash(backbone_state(tmp_path / "two.ckpt"))

    cache = tmp_path / "cache"
    one, rec_one = checkpoint_descriptors(small_extractor, tmp_path / "one.ckpt", session, cache)
    two, rec_two = checkpoint_descriptors(small_extractor, tmp_path / "two.ckpt", session, cache)
    changed, rec_changed = checkpoint_descriptors(small_extractor, tmp_path / "changed.ckpt",
                                                  session, cache)
    assert rec_one["cache_key"] == rec_two["cache_key"] != rec_changed["cache_key"]
    assert rec_one["backbone_sha256"] == state_hash(backbone_state(tmp_path / "one.ckpt"))
    np.testing.assert_array_equal(one, two)
    np.testing.assert_array_equal(np.load(rec_changed["cache_file"]), changed)
    assert not np.allclose(one, changed, atol=1e-4)
    assert len(list((cache / "features").glob("*.npy"))) == 2
