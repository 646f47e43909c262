"""Resume of a real Lightning fit, in process (seconds): from the checkpoint saved when the fit
is stopped, and from an every-N-steps checkpoint, the resumed fit sees the remaining batches
in the same order and ends with exactly the weights of an uninterrupted fit."""

from __future__ import annotations

import numpy as np
import pytest
import pytorch_lightning as pl
import torch

from vpcframe.config.schema import DataConfig, ModelConfig, TrainerConfig
from vpcframe.extractors.colorhist import ColorHistConfig, ColorHistExtractor
from vpcframe.stages.finetune import build_classifier, fine_tune, make_datamodule
from vpcframe.training import checkpoints


class _Record(pl.Callback):
    def __init__(self, seen: list, stop_at: int | None) -> None:
        self.seen, self.stop_at = seen, stop_at

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx) -> None:
        self.seen.append(batch[2].tolist())  # the dataset indices of the batch

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx) -> None:
        if self.stop_at is not None and trainer.global_step == self.stop_at:
            trainer._signal_connector.received_sigterm = True  # what SIGTERM does


@pytest.fixture
def fit(tmp_path, monkeypatch):
    rng = np.random.default_rng(0)
    images = rng.integers(0, 256, size=(80, 16, 16, 3), dtype=np.uint8)
    labels = rng.integers(0, 4, size=80).astype(np.int64)

    def run(tag: str, resume: bool, stop_at: int | None = None, every: int | None = None):
        pl.seed_everything(0, verbose=False)
        cfg = TrainerConfig(max_epochs=1, enable_progress_bar=False, num_threads=1,
                            checkpoint_every_n_steps=every)
        job = checkpoints.configure_job({"cfg": 1}, tmp_path / "outputs", None, resume, f"run-{tag}")
        seen: list = []
        real = checkpoints.fit_setup

        def with_recorder(trainer_cfg, job):
            setup = real(trainer_cfg, job)
            setup.callbacks.append(_Record(seen, stop_at))
            return setup

        monkeypatch.setattr(checkpoints, "fit_setup", with_recorder)
        dm = make_datamodule(images, labels, images[:10], labels[:10],
                             DataConfig(batch_size=8, val_fraction=0.1), 0)
        model = build_classifier(ColorHistExtractor(ColorHistConfig(image_size=16)), 4,
                                 ModelConfig(), True)
        try:
            result = fine_tune(model, dm, cfg, tmp_path / tag, job=job)
        except SystemExit:  # Lightning's SIGTERMException
            return None, seen
        finally:
            monkeypatch.setattr(checkpoints, "fit_setup", real)
        return torch.cat([p.detach().flatten() for p in result.model.parameters()]), seen

    return run


@pytest.mark.parametrize("source", ["interrupted", "every_n_steps"])
def test_resumed_fit_ends_with_the_uninterrupted_weights(fit, tmp_path, monkeypatch, source):
    on_exception = checkpoints.InterruptionCheckpoint.on_exception
    reference, all_batches = fit("ref", resume=False)
    assert len(all_batches) == 9
    if source == "every_n_steps":  # killed without a chance to save: only the step-3 one
        monkeypatch.setattr(checkpoints.InterruptionCheckpoint, "on_exception", lambda *a: None)
        _, first = fit("cut", resume=False, stop_at=5, every=3)
        done = 3
    else:
        _, first = fit("cut", resume=False, stop_at=3)
        done = 3
    monkeypatch.setattr(checkpoints.InterruptionCheckpoint, "on_exception", on_exception)
    (ckpt,) = list((tmp_path / "outputs" / "resume").rglob(checkpoints.CKPT_NAME))
    weights, rest = fit("resumed", resume=True)
    assert first == all_batches[: len(first)]
    assert rest == all_batches[done:]
    assert torch.equal(weights, reference)
    assert not ckpt.exists()  # a completed fit leaves nothing to resume
