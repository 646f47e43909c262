"""Stage 5: fine-tune the extractor's backbone with a new K-way head (Lightning fit)."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytorch_lightning as pl
import torch
from pytorch_lightning.callbacks import ModelCheckpoint

from vpcframe.config.schema import DataConfig, ModelConfig, TrainerConfig
from vpcframe.plugins.calls import plugin_call
from vpcframe.plugins.contracts import Extractor
from vpcframe.training import checkpoints
from vpcframe.training.data import PlaceDataModule
from vpcframe.training.env_callbacks import callbacks_from_env
from vpcframe.training.module import PlaceClassifier
from vpcframe.training.rank_launch import cluster_plugins

log = logging.getLogger(__name__)


@dataclass
class FitResult:
    model: PlaceClassifier
    #: Path of the checkpoint whose weights ``model`` holds (best on val/loss, else last).
    checkpoint: Path | None


def build_classifier(extractor: Extractor, n_classes: int, model_cfg: ModelConfig,
                     augment: bool) -> PlaceClassifier:
    """``extractor``'s fresh backbone with a new ``n_classes``-way head; an exception from the
    plugin's ``build_backbone`` is a :class:`~vpcframe.plugins.calls.PluginCallError`."""
    with plugin_call(extractor, "build_backbone()"):
        backbone, feature_dim = extractor.build_backbone()
    return PlaceClassifier(backbone, feature_dim, n_classes, extractor.preprocess, model_cfg,
                           augment=augment)


def check_accelerator(cfg: TrainerConfig) -> None:
    """Raise ``ValueError`` (one line) when ``trainer.accelerator`` names a device kind torch
    cannot see here (``gpu``/``cuda`` without CUDA, ``mps`` without Metal), before the stages
    that would otherwise fail deep inside Lightning."""
    accelerator = str(cfg.accelerator).lower()
    if accelerator in ("gpu", "cuda") and not torch.cuda.is_available():
        raise ValueError(f"trainer.accelerator={cfg.accelerator}: torch sees no CUDA device on this "
                         "machine (torch.cuda.is_available() is False); use trainer=cpu, or "
                         "trainer.accelerator=auto")
    if accelerator == "mps" and not torch.backends.mps.is_available():
        raise ValueError(f"trainer.accelerator={cfg.accelerator}: torch sees no Metal (MPS) device on "
                         "this machine; use trainer=cpu, or trainer.accelerator=auto")


def apply_num_threads(cfg: TrainerConfig) -> None:
    """Set torch's intra-op thread count from ``trainer.num_threads`` (no-op when ``None``)."""
    if cfg.num_threads is not None and torch.get_num_threads() != cfg.num_threads:
        log.info("torch CPU threads: %d (trainer.num_threads)", cfg.num_threads)
        torch.set_num_threads(cfg.num_threads)


def build_trainer(trainer_cfg: TrainerConfig, job_dir: Path, logger: Any | None,
                  has_val: bool, extra_callbacks: tuple = ()) -> tuple[pl.Trainer, ModelCheckpoint]:
    checkpoint = ModelCheckpoint(
        dirpath=str(job_dir / "checkpoints"),
        filename="best",
        monitor="val/loss" if has_val else None,
        mode="min",
        # last.ckpt is a link to the checkpoint written in the same step (without a val split:
        # every epoch's), not a second full write of the weights and optimiser state.
        save_last="link",
        save_top_k=1,
    )
    trainer = pl.Trainer(
        accelerator=trainer_cfg.accelerator,
        devices=trainer_cfg.devices,
        strategy=trainer_cfg.strategy,
        precision=trainer_cfg.precision,
        max_epochs=trainer_cfg.max_epochs,
        limit_train_batches=trainer_cfg.limit_train_batches,
        log_every_n_steps=trainer_cfg.log_every_n_steps,
        gradient_clip_val=trainer_cfg.gradient_clip_val,
        deterministic=trainer_cfg.deterministic,
        enable_progress_bar=trainer_cfg.enable_progress_bar,
        num_sanity_val_steps=0,
        limit_val_batches=1.0 if has_val else 0,
        logger=logger if logger is not None else False,
        # + callbacks a sweeper asked this job for (the Optuna sweeper's pruning reporter)
        callbacks=[checkpoint, *extra_callbacks, *callbacks_from_env()],
        default_root_dir=str(job_dir),
        enable_model_summary=False,
        plugins=cluster_plugins(trainer_cfg) or None,  # spawned ranks: one world, under SLURM too
    )
    return trainer, checkpoint


def fine_tune(model: PlaceClassifier, datamodule: PlaceDataModule, trainer_cfg: TrainerConfig,
              job_dir: Path, logger: Any | None = None,
              job: checkpoints.JobCheckpoints | None = None) -> FitResult:
    """Fit ``model``; afterwards it holds the best checkpoint's weights (by ``val/loss``; without
    a validation split, the last epoch's, which it already holds: nothing is read back).
    ``job``: the job's resume checkpoints (``None``: none written, the fit starts afresh)."""
    has_val = len(datamodule.val_set) > 0
    resume = checkpoints.fit_setup(trainer_cfg, job)  # interruption / every-N checkpoints, resume
    trainer, checkpoint = build_trainer(trainer_cfg, job_dir, logger, has_val,
                                        tuple(resume.callbacks))
    resume.prepare(datamodule)
    trainer.fit(model, datamodule=datamodule, ckpt_path=resume.ckpt_path)
    best = checkpoint.best_model_path or checkpoint.last_model_path
    path = Path(best) if best else None
    # One process and no val split: the checkpoint is the weights ``model`` holds already.
    read_back = has_val or trainer.world_size > 1
    if read_back and path is not None and path.exists():
        state = torch.load(path, map_location="cpu", weights_only=True)["state_dict"]
        model.load_state_dict(state)
        log.info("loaded weights of %s", path)
    return FitResult(model=model, checkpoint=path)


def make_datamodule(train_images, train_labels, test_images, test_labels, data_cfg: DataConfig,
                    seed: int) -> PlaceDataModule:
    return PlaceDataModule(
        train_images, train_labels, test_images, test_labels,
        batch_size=data_cfg.batch_size, eval_batch_size=data_cfg.eval_batch_size,
        num_workers=data_cfg.num_workers, val_fraction=data_cfg.val_fraction, seed=seed,
    )
