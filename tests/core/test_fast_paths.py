"""The fast data and inference paths give exactly what the per-item / Lightning paths gave."""

from __future__ import annotations

import numpy as np
import pytorch_lightning as pl
import torch
from torch import nn
from torch.utils.data import DataLoader, default_collate

from vpcframe.config.schema import ModelConfig, TrainerConfig
from vpcframe.stages.evaluate import predict_test_logits
from vpcframe.stages.finetune import fine_tune
from vpcframe.training.data import LabelledImages, PlaceDataModule
from vpcframe.training.module import PlaceClassifier


def to_float(images: torch.Tensor) -> torch.Tensor:
    return images.permute(0, 3, 1, 2).contiguous().float() / 255.0


def tiny_model(n_classes: int = 5) -> PlaceClassifier:
    torch.manual_seed(0)
    backbone = nn.Sequential(nn.Conv2d(3, 4, 3, padding=1), nn.BatchNorm2d(4), nn.ReLU(),
                             nn.Dropout(0.5), nn.AdaptiveAvgPool2d(1), nn.Flatten())
    return PlaceClassifier(backbone, 4, n_classes, to_float, ModelConfig(scheduler="none"),
                           augment=False)


def images_and_labels(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    return (rng.integers(0, 256, (n, 8, 8, 3), dtype=np.uint8),
            rng.integers(-1, 5, n).astype(np.int64))


def memmapped(images: np.ndarray, tmp_path) -> np.ndarray:
    np.save(tmp_path / "images.npy", images)
    return np.load(tmp_path / "images.npy", mmap_mode="r")


class PerItem(LabelledImages):
    """The old loading path: the DataLoader calls ``__getitem__`` per item, then collates."""

    __getitems__ = None


def test_batched_loader_equals_per_item_indexing_in_the_seeded_order(tmp_path):
    images, labels = images_and_labels(83)
    mm = memmapped(images, tmp_path)
    dm = PlaceDataModule(mm, labels, mm, labels, batch_size=16, eval_batch_size=32,
                         val_fraction=0.2, seed=7)
    for loader, dataset, shuffle, bs in ((dm.train_dataloader(), dm.train_set, True, 16),
                                         (dm.val_dataloader(), dm.val_set, False, 32),
                                         (dm.test_dataloader(), dm.test_set, False, 32)):
        # The old path: per-item tensors and the default collate, same sampler and seed.
        gen = torch.Generator().manual_seed(7) if shuffle else None
        per_item = PerItem(dataset.images, dataset.labels, dataset.indices)
        expected = list(DataLoader(per_item, batch_size=bs, shuffle=shuffle, generator=gen,
                                   collate_fn=default_collate))
        got = list(loader)
        assert len(got) == len(expected) > 0
        for (gi, gl, gx), (ei, el, ex) in zip(got, expected):
            assert gi.dtype == torch.uint8 and gi.shape == ei.shape
            assert torch.equal(gi, ei) and torch.equal(gl, el) and torch.equal(gx, ex)
        seen = torch.cat([x for _, _, x in got]).numpy()
        assert sorted(seen) == sorted(dataset.indices)
    # The batches are copies: the memory-mapped source stays untouched and read-only.
    first = next(iter(dm.test_dataloader()))[0]
    first.zero_()
    assert np.array_equal(mm[:32], images[:32])


def test_fast_predict_gives_the_logits_of_lightning_test(tmp_path):
    images, labels = images_and_labels(70, seed=1)
    dm = PlaceDataModule(images, labels.clip(0), images, labels, batch_size=16,
                         eval_batch_size=32, val_fraction=0.0)
    model = tiny_model()
    fine_tune(model, dm, TrainerConfig(max_epochs=1, enable_progress_bar=False), tmp_path)
    model.train()  # predict must switch to eval itself (dropout off, BN running stats)
    fast = predict_test_logits(model, dm, TrainerConfig(enable_progress_bar=False))
    assert model.training, "predict restores the mode it found"
    assert fast.shape == (70, 5) and fast.dtype == np.float32
    trainer = pl.Trainer(accelerator="cpu", devices=1, logger=False, enable_checkpointing=False,
                         enable_model_summary=False, enable_progress_bar=False)
    trainer.test(model, datamodule=dm, verbose=False)
    np.testing.assert_allclose(fast, model.test_logits, rtol=1e-5, atol=1e-6)
    # Deterministic and in session order: the logits of image i are the model's on image i.
    model.eval()
    with torch.inference_mode():
        direct = model(torch.from_numpy(images[[0, 33, 69]])).numpy()
    np.testing.assert_allclose(fast[[0, 33, 69]], direct, rtol=1e-5, atol=1e-6)


def test_fit_without_val_keeps_the_final_weights_and_links_last(tmp_path):
    images, labels = images_and_labels(40, seed=2)
    dm = PlaceDataModule(images, labels.clip(0), images, labels, batch_size=8, val_fraction=0.0)
    model = tiny_model()
    result = fine_tune(model, dm, TrainerConfig(max_epochs=2, enable_progress_bar=False), tmp_path)
    state = torch.load(result.checkpoint, map_location="cpu", weights_only=True)["state_dict"]
    for name, value in model.state_dict().items():
        assert torch.equal(state[name], value), name
    last = tmp_path / "checkpoints" / "last.ckpt"
    assert last.exists()
    assert torch.load(last, map_location="cpu", weights_only=True)["global_step"] == 10


def test_backbone_gets_channels_last_input_with_the_same_logits():
    seen = []
    model = tiny_model()
    model.backbone.register_forward_pre_hook(lambda _, args: seen.append(args[0]))
    images = torch.from_numpy(images_and_labels(6)[0])
    model.eval()
    with torch.inference_mode():
        fast = model(images)
        model.channels_last = False
        plain = model(images)
    assert seen[0].is_contiguous(memory_format=torch.channels_last)
    # Without it the backbone gets the preprocessing's output as it is.
    assert seen[1].stride() == to_float(images).stride()
    assert seen[0].shape == seen[1].shape == (6, 3, 8, 8)
    torch.testing.assert_close(fast, plain, rtol=1e-5, atol=1e-6)
