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
    def __init__(self, seen: list, stop_at: int | None, vals: list | None = None,
                 stop_in_val: int | None = None) -> None:
        self.seen, self.stop_at, self.vals, self.stop_in_val = seen, stop_at, vals, stop_in_val

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx) -> None:
        self.seen.append(batch[2].tolist())  # the dataset indices of the batch

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx) -> None:
        if self.stop_at is not None and trainer.global_step == self.stop_at:
            trainer._signal_connector.received_sigterm = True  # what SIGTERM does

    def on_validation_end(self, trainer, pl_module) -> None:
        if self.vals is not None:
            self.vals.append((trainer.global_step, float(trainer.callback_metrics["val/loss"])))
        if self.stop_in_val is not None and trainer.global_step == self.stop_in_val:
            trainer._signal_connector.received_sigterm = True  # SIGTERM during validation


@pytest.fixture
def fit(tmp_path, monkeypatch):
    rng = np.random.default_rng(0)
    images = rng.integers(0, 256, size=(80, 16, 16, 3), dtype=np.uint8)
    labels = rng.integers(0, 4, size=80).astype(np.int64)

    def run(tag: str, resume: bool, stop_at: int | None = None, every: int | None = None,
            epochs: int = 1, vals: list | None = None, stop_in_val: int | None = None,
            model_cfg: ModelConfig | None = None):
        pl.seed_everything(0, verbose=False)
        cfg = TrainerConfig(max_epochs=epochs, enable_progress_bar=False, num_threads=1,
                            checkpoint_every_n_steps=every)
        job = checkpoints.configure_job({"cfg": 1}, tmp_path / "outputs", None, resume, f"run-{tag}")
        seen: list = []
        real = checkpoints.fit_setup

        def with_recorder(trainer_cfg, job):
            setup = real(trainer_cfg, job)
            setup.callbacks.append(_Record(seen, stop_at, vals, stop_in_val))
            return setup

        monkeypatch.setattr(checkpoints, "fit_setup", with_recorder)
        dm = make_datamodule(images, labels, images[:10], labels[:10],
                             DataConfig(batch_size=8, val_fraction=0.1), 0)
        model = build_classifier(ColorHistExtractor(ColorHistConfig(image_size=16)), 4,
                                 model_cfg or ModelConfig(), True)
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


@pytest.mark.parametrize("case", ["every_n_steps_on_last_batch", "sigterm_during_validation"])
@pytest.mark.parametrize("scheduler", ["cosine", "step"])
def test_resume_at_an_epoch_boundary_loses_no_epoch(fit, tmp_path, monkeypatch, case, scheduler):
    """Issue #27 item 1: a checkpoint on an epoch's last batch (every 9 steps, 9 batches an
    epoch) or at an epoch's end (SIGTERM during validation) resumed to the uninterrupted fit:
    every epoch's batches in order, the same validation losses, the same weights."""
    model_cfg = ModelConfig(scheduler=scheduler, step_size_epochs=1)
    ref_vals: list = []
    reference, all_batches = fit("ref", resume=False, epochs=3, vals=ref_vals, model_cfg=model_cfg)
    assert len(all_batches) == 27 and [s for s, _ in ref_vals] == [9, 18, 27]
    cut_vals: list = []
    if case == "every_n_steps_on_last_batch":  # killed at step 12, after the step-9 checkpoint
        on_exception = checkpoints.InterruptionCheckpoint.on_exception
        monkeypatch.setattr(checkpoints.InterruptionCheckpoint, "on_exception", lambda *a: None)
        fit("cut", resume=False, stop_at=12, every=9, epochs=3, vals=cut_vals, model_cfg=model_cfg)
        monkeypatch.setattr(checkpoints.InterruptionCheckpoint, "on_exception", on_exception)
        done = 9
    else:
        fit("cut", resume=False, stop_in_val=18, epochs=3, vals=cut_vals, model_cfg=model_cfg)
        done = 18
    vals: list = []
    weights, rest = fit("resumed", resume=True, epochs=3, vals=vals, model_cfg=model_cfg)
    assert rest == all_batches[done:]
    assert [v for v in cut_vals if v[0] <= done] + vals == ref_vals
    assert torch.equal(weights, reference)


def test_damaged_checkpoints_are_never_chosen(tmp_path, caplog):
    """Issue #27 item 9 on real checkpoint files: size and SHA-256 are recorded beside each;
    a truncated last one falls back to the previous one, a damaged only one to a fresh start,
    each said in one line; an explicit truncated ``trainer.ckpt_path`` is a one-line error."""
    from vpcframe.training import verified

    folder = tmp_path / "resume"
    folder.mkdir()
    for step in (3, 6):
        tmp = folder / "new.tmp"
        torch.save({"w": torch.full((1000,), float(step)), "global_step": step}, tmp)
        verified.commit(folder, tmp, "run-1", {"global_step": step, "epoch": 0})
    last, previous = folder / verified.LAST, folder / verified.PREVIOUS
    assert verified.choose(folder) == last
    assert torch.load(previous, weights_only=True)["global_step"] == 3

    last.write_bytes(last.read_bytes()[:2000])
    with caplog.at_level("WARNING"):
        assert verified.choose(folder) == previous
    (line,) = [r.getMessage() for r in caplog.records if "damaged" in r.getMessage()]
    assert str(last) in line and str(previous) in line and "bytes" in line
    assert not last.exists()

    data = bytearray(previous.read_bytes())
    data[-100] ^= 0xFF  # same size, one byte changed
    previous.write_bytes(bytes(data))
    caplog.clear()
    with caplog.at_level("WARNING"):
        assert verified.choose(folder) is None
    (line,) = [r.getMessage() for r in caplog.records if "damaged" in r.getMessage()]
    assert "SHA-256" in line and "from scratch" in line

    explicit = tmp_path / "given.ckpt"
    torch.save({"w": torch.zeros(1000)}, explicit)
    explicit.write_bytes(explicit.read_bytes()[:1500])
    job = checkpoints.JobCheckpoints(folder, False, "run-2", str(explicit))
    with pytest.raises(ValueError, match=r"trainer.ckpt_path=.*given.ckpt.*cannot be resumed"):
        job.resume_path()


def test_resume_of_a_changed_config_says_so(tmp_path, caplog, monkeypatch):
    """``resume=true`` whose config has no checkpoint while another config has one (the
    config changed since the interruption): one line saying so, then a fresh start."""
    other = checkpoints.configure_job({"cfg": 1}, tmp_path, None, False, "run-1")
    other.folder.mkdir(parents=True)
    torch.save({"w": torch.zeros(10)}, other.path)
    job = checkpoints.configure_job({"cfg": 2}, tmp_path, None, True, "run-2")
    with caplog.at_level("WARNING"):
        assert job.resume_path() is None
    (line,) = [r.getMessage() for r in caplog.records if "no checkpoint for this config" in
               r.getMessage()]
    assert "config changed" in line and "from scratch" in line
