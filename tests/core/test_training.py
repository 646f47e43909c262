"""The Lightning pieces: data module, classifier, freezing, augmentation, fit + test."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from torch import nn

from vpcframe.config.schema import ModelConfig, TrainerConfig
from vpcframe.stages.evaluate import predict_test_logits
from vpcframe.stages.finetune import fine_tune
from vpcframe.training.augment import random_shift
from vpcframe.training.data import PlaceDataModule, split_train_val
from vpcframe.training.module import PlaceClassifier, freeze_parameters


def to_float(images: torch.Tensor) -> torch.Tensor:
    return images.permute(0, 3, 1, 2).float() / 255.0


def small_backbone() -> tuple[nn.Module, int]:
    net = nn.Sequential()
    net.add_module("conv", nn.Conv2d(3, 8, 3, padding=1))
    net.add_module("act", nn.ReLU())
    net.add_module("pool", nn.AdaptiveAvgPool2d(1))
    net.add_module("flat", nn.Flatten())
    return net, 8


def colour_classes(n_per_class: int, seed: int = 0):
    """Three classes of 16x16 images: mostly red, green or blue, with noise."""
    rng = np.random.default_rng(seed)
    images, labels = [], []
    for c in range(3):
        base = np.zeros((n_per_class, 16, 16, 3), dtype=np.float64)
        base[..., c] = 200
        noisy = base + rng.normal(0, 25, base.shape)
        images.append(np.clip(noisy, 0, 255).astype(np.uint8))
        labels.append(np.full(n_per_class, c))
    return np.concatenate(images), np.concatenate(labels).astype(np.int64)


def test_split_is_seeded_disjoint_and_complete():
    labels = np.zeros(50, dtype=np.int64)
    a, b = split_train_val(labels, 0.2, seed=3), split_train_val(labels, 0.2, seed=3)
    assert np.array_equal(a.val, b.val) and len(a.val) == 10
    assert set(a.train) | set(a.val) == set(range(50)) and not set(a.train) & set(a.val)
    assert not np.array_equal(a.val, split_train_val(labels, 0.2, seed=4).val)
    with pytest.raises(ValueError, match="data.val_fraction"):
        split_train_val(labels, 1.0, seed=0)


def test_freeze_by_prefix_and_unknown_prefix_error():
    backbone, _ = small_backbone()
    assert freeze_parameters(backbone, ["conv.weight"], freeze_all=False) == 1
    assert not backbone.conv.weight.requires_grad and backbone.conv.bias.requires_grad
    with pytest.raises(ValueError, match="model.frozen prefix 'layer9'.*top-level names are: conv"):
        freeze_parameters(small_backbone()[0], ["layer9"], freeze_all=False)


@pytest.mark.parametrize("key,value,match", [
    ("optimizer", "lbfgs", "model.optimizer"), ("scheduler", "poly", "model.scheduler"),
    ("lr", 0.0, "model.lr"), ("label_smoothing", 1.0, "model.label_smoothing"),
])
def test_model_config_validation_names_the_key(key, value, match):
    with pytest.raises(ValueError, match=match):
        ModelConfig(**{key: value})


def test_random_shift_moves_content_and_keeps_shape():
    torch.manual_seed(0)
    x = torch.zeros(1, 1, 20, 20)
    x[0, 0, 10, 10] = 1.0
    moved = False
    for _ in range(20):
        y = random_shift(x, max_fraction=0.1)
        assert y.shape == x.shape
        assert y.sum() == 1.0  # the bright pixel is moved, never lost or duplicated
        moved |= bool(y[0, 0, 10, 10] == 0)
    assert moved


def test_fit_learns_separable_classes_and_test_returns_ordered_logits(tmp_path):
    images, labels = colour_classes(40)
    test_images, test_labels = colour_classes(10, seed=1)
    test_labels[::7] = -1  # invalid test images are still predicted
    dm = PlaceDataModule(images, labels, test_images, test_labels, batch_size=16,
                         eval_batch_size=32, val_fraction=0.25, seed=0)
    backbone, dim = small_backbone()
    model = PlaceClassifier(backbone, dim, 3, to_float, ModelConfig(lr=0.05, scheduler="none"),
                            augment=False)
    before = [p.detach().clone() for p in model.parameters()]
    trainer_cfg = TrainerConfig(max_epochs=15, enable_progress_bar=False, log_every_n_steps=1)
    result = fine_tune(model, dm, trainer_cfg, tmp_path)
    assert result.checkpoint is not None and result.checkpoint.exists()
    assert result.checkpoint.parent == tmp_path / "checkpoints"
    assert any(not torch.equal(a, b) for a, b in zip(before, model.parameters()))
    logits = predict_test_logits(result.model, dm, trainer_cfg)
    assert logits.shape == (30, 3) and logits.dtype == np.float32
    truth = np.repeat(np.arange(3), 10)
    assert (logits.argmax(1) == truth).mean() > 0.9
    # Same order as the test images: re-run the model by hand on a few.
    with torch.inference_mode():
        model.eval()
        direct = model(torch.from_numpy(test_images[:5])).numpy()
    np.testing.assert_allclose(direct, logits[:5], rtol=1e-4, atol=1e-5)


def test_frozen_backbone_trains_only_the_head(tmp_path):
    images, labels = colour_classes(8)
    dm = PlaceDataModule(images, labels, images, labels, batch_size=8, val_fraction=0.0)
    backbone, dim = small_backbone()
    model = PlaceClassifier(backbone, dim, 3, to_float, ModelConfig(freeze_backbone=True))
    conv_before = backbone.conv.weight.detach().clone()
    head_before = model.head.weight.detach().clone()
    fine_tune(model, dm, TrainerConfig(max_epochs=2, enable_progress_bar=False), tmp_path)
    assert torch.equal(conv_before, model.backbone.conv.weight)
    assert not torch.equal(head_before, model.head.weight)


def test_num_threads_sets_torch_threads_and_none_leaves_them():
    from vpcframe.stages.finetune import apply_num_threads

    before = torch.get_num_threads()
    try:
        apply_num_threads(TrainerConfig(num_threads=None))
        assert torch.get_num_threads() == before
        apply_num_threads(TrainerConfig(num_threads=1))
        assert torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(before)
