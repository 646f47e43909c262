"""Checkpoints that survive an interruption, and resuming a rerun of the same config.

- ``trainer.checkpoint_every_n_steps=N`` saves ``<resume dir>/last.ckpt`` every N optimizer
  steps; a SIGTERM / SIGINT during ``fit`` stops at the next batch boundary and saves it too
  (then the job exits 143 / 130, see :mod:`vpcframe.cli.signals`).
- ``trainer.ckpt_path=auto`` (or the top-level ``resume=true``) on a rerun of the same config
  continues from that checkpoint; ``trainer.ckpt_path=<file>`` resumes from a given one. The
  new MLflow run is tagged ``vpcframe.resumed_from_run`` with the interrupted run's id.
- The resume folder is ``<paths.outputs>/resume/<key>/``, ``key`` a hash of the resolved
  config without the keys that change no result (:func:`vpcframe.config.digest.config_hash`).
  It is emptied when a fit completes, so a finished config starts afresh.

Exactness (single process, CPU): the checkpoint holds, besides Lightning's model, optimizer,
scheduler and loop state, the global torch / NumPy / Python random states and the training
loader's position (:class:`ResumableLoader`: the shuffle generator's state at the start of the
epoch and the number of batches done), so a resumed fit sees the same batches, the same
augmentation and ends with the same weights as an uninterrupted one. With several processes
(DDP) the loader is not wrapped: a resume is then approximate within the epoch.
"""

from __future__ import annotations

import logging
import os
import random
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping

import numpy as np
import pytorch_lightning as pl
import torch

from vpcframe.tracking import names
from vpcframe.training import verified
from vpcframe.training.job_checkpoints import CKPT_NAME, JobCheckpoints, configure_job

log = logging.getLogger(__name__)

RESUMED_FROM_TAG = names.RESUMED_FROM_TAG


class ResumableLoader:
    """A training DataLoader that can restart in the middle of an epoch.

    ``state_dict()`` is the shuffle generator's state captured just before the epoch's
    iterator was made, and :attr:`batches_done` (kept up to date by
    :class:`InterruptionCheckpoint`). After ``load_state_dict`` the next iteration restores
    that generator state (same permutation) and skips the batches already done. Lightning
    stores and restores the state of such "stateful" loaders with the checkpoint.
    """

    def __init__(self, loader: torch.utils.data.DataLoader) -> None:
        self.loader = loader
        self.batches_done = 0
        self._epoch_state: torch.Tensor | None = None
        self._pending: dict[str, Any] | None = None

    def __len__(self) -> int:
        return len(self.loader)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.loader, name)

    def __iter__(self) -> Iterator[Any]:
        generator = self.loader.generator
        skip = 0
        if self._pending is not None:
            state, skip = self._pending.get("generator_state"), int(self._pending.get("batches_done", 0))
            self._pending = None
            if generator is not None and state is not None:
                generator.set_state(torch.as_tensor(state, dtype=torch.uint8))
        self._epoch_state = generator.get_state().clone() if generator is not None else None
        self.batches_done = skip
        iterator = iter(self.loader)
        for _ in range(skip):
            next(iterator)
        yield from iterator

    def state_dict(self) -> dict[str, Any]:
        if self.batches_done >= len(self.loader):
            # The epoch is over: the next one starts from the generator as it is now (its
            # permutation is drawn when that epoch's iterator starts), skipping nothing.
            generator = self.loader.generator
            return {"generator_state": generator.get_state() if generator is not None else None,
                    "batches_done": 0}
        return {"generator_state": self._epoch_state, "batches_done": self.batches_done}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if self._preloaded:  # already applied from the checkpoint file (see preload)
            self._preloaded = False
            return
        self._pending = dict(state)

    _preloaded = False

    def preload(self, ckpt_path: str) -> None:
        """Take the loader state from the checkpoint file before ``fit`` starts. Lightning
        iterates the training loader once before it restores the loops (to count the steps
        for the LR schedule), so a state restored by Lightning would come too late for the
        resumed epoch."""
        ckpt = torch.load(ckpt_path, map_location="cpu", weights_only=True)
        states = (ckpt.get("loops", {}).get("fit_loop", {}).get("state_dict", {})
                  .get("combined_loader") or [])
        if states:
            self._pending, self._preloaded = dict(states[0]), True


def _rng_state() -> dict[str, Any]:
    """Global random states as tensors and plain Python values (``torch.load`` with
    ``weights_only=True`` must still read the checkpoint)."""
    name, keys, pos, has_gauss, cached = np.random.get_state()
    return {"torch": torch.get_rng_state(),
            "numpy": [name, torch.from_numpy(keys.astype(np.int64)), int(pos), int(has_gauss),
                      float(cached)],
            "python": random.getstate()}


def _set_rng_state(state: Mapping[str, Any]) -> None:
    torch.set_rng_state(torch.as_tensor(state["torch"], dtype=torch.uint8))
    name, keys, pos, has_gauss, cached = state["numpy"]
    np.random.set_state((name, np.asarray(keys, dtype=np.int64).astype(np.uint32), pos, has_gauss,
                         cached))
    version, internal, gauss = state["python"]
    random.setstate((version, tuple(internal), gauss))


class InterruptionCheckpoint(pl.Callback):
    """Saves the resume checkpoint every N steps and when ``fit`` is interrupted; while ``fit``
    runs, a signal stops it at the next batch boundary (a consistent state to save).

    A checkpoint that falls on an epoch's last batch is written once that epoch has ended
    (validation, epoch-end hooks, LR scheduler step done), when the next epoch starts: saved
    on the batch itself, Lightning would resume past the epoch's validation and end hooks, and
    the loader would skip the whole next epoch (issue #27, item 1)."""

    def __init__(self, job: JobCheckpoints, every_n_steps: int | None,
                 loader: ResumableLoader | None) -> None:
        self.job, self.every = job, every_n_steps
        self.loader = loader
        self._rng_at_boundary: dict[str, Any] | None = None
        self._due_at_epoch_start = False
        self._saving_at_epoch_start = False

    # What Lightning stores in the checkpoint for this callback.
    def state_dict(self) -> dict[str, Any]:
        return {"rng": self._rng_at_boundary or _rng_state()}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        if "rng" in state_dict:
            _set_rng_state(state_dict["rng"])

    def on_save_checkpoint(self, trainer, pl_module, checkpoint: dict[str, Any]) -> None:
        if self._saving_at_epoch_start:
            # Lightning counted the new epoch as "ready" just before this hook: saved as is,
            # it would resume inside an epoch that never started. Undo that count, so the
            # checkpoint is the state at the end of the previous epoch.
            progress = checkpoint["loops"]["fit_loop"]["epoch_progress"]
            for counts in (progress["total"], progress["current"]):
                counts["ready"] = counts["started"]

    def on_load_checkpoint(self, trainer, pl_module, checkpoint: dict[str, Any]) -> None:
        # Before the callbacks' states are loaded: the job folder (the ModelCheckpoint's
        # dirpath) is new on each rerun, and Lightning forgets the best score of a checkpoint
        # from another folder, so the best epoch before the interruption would be lost.
        for callback in trainer.checkpoint_callbacks:
            state = checkpoint.get("callbacks", {}).get(callback.state_key)
            if state and callback.dirpath:
                _carry_best_checkpoint(state, callback.dirpath)

    def on_train_start(self, trainer: pl.Trainer, pl_module: pl.LightningModule) -> None:
        connector = trainer._signal_connector
        self._stop_softly(lambda: setattr(connector, "received_sigterm", True))

    def _stop_softly(self, action: Callable[[], None] | None) -> None:
        if self.job.stop_softly is not None:
            self.job.stop_softly(action)

    def on_train_epoch_start(self, trainer: pl.Trainer, pl_module: pl.LightningModule) -> None:
        if self._due_at_epoch_start:
            self._due_at_epoch_start = False
            self._rng_at_boundary = _rng_state()
            self._saving_at_epoch_start = True
            try:
                self.save(trainer, "every_n_steps")
            finally:
                self._saving_at_epoch_start = False

    def on_train_epoch_end(self, trainer: pl.Trainer, pl_module: pl.LightningModule) -> None:
        self._rng_at_boundary = _rng_state()  # after validation: what the next epoch starts with

    def on_train_batch_end(self, trainer: pl.Trainer, pl_module, outputs, batch, batch_idx) -> None:
        if self.loader is not None:
            self.loader.batches_done = batch_idx + 1
        self._rng_at_boundary = _rng_state()
        if self.every and trainer.global_step > 0 and trainer.global_step % self.every == 0:
            if batch_idx + 1 >= trainer.num_training_batches:
                self._due_at_epoch_start = True
            else:
                self.save(trainer, "every_n_steps")

    def on_train_end(self, trainer: pl.Trainer, pl_module: pl.LightningModule) -> None:
        self._stop_softly(None)
        shutil.rmtree(self.job.folder, ignore_errors=True)  # finished: nothing to resume

    def on_exception(self, trainer: pl.Trainer, pl_module, exception: BaseException) -> None:
        self._stop_softly(None)
        epoch = trainer.fit_loop.epoch_progress.current
        batches = trainer.fit_loop.epoch_loop.batch_progress.current
        if epoch.started != epoch.completed and batches.ready >= trainer.num_training_batches:
            # Between an epoch's last batch and its end (validation): no state Lightning
            # resumes from exactly; the previous checkpoint stays the one to resume from.
            log.info("no checkpoint at step %d: interrupted during the epoch's end",
                     trainer.global_step)
        elif trainer.global_step > 0:
            self.save(trainer, f"interrupted ({type(exception).__name__})")

    def save(self, trainer: pl.Trainer, why: str) -> None:
        self.job.folder.mkdir(parents=True, exist_ok=True)
        tmp = self.job.folder / f".{CKPT_NAME}.{os.getpid()}.tmp"
        trainer.save_checkpoint(str(tmp))
        path = verified.commit(self.job.folder, tmp, self.job.run_id,
                               {"global_step": int(trainer.global_step),
                                "epoch": int(trainer.current_epoch)})
        log.info("checkpoint at step %d (%s): %s", trainer.global_step, why, path)


def _carry_best_checkpoint(state: dict[str, Any], new_dir: str) -> None:
    """Copy the best checkpoint(s) named in a ModelCheckpoint ``state`` from its former folder
    into ``new_dir`` and point ``state`` at the copies (nothing when the files are gone)."""
    old_dir = state.get("dirpath")
    if not old_dir or Path(old_dir) == Path(new_dir):
        return
    moved: dict[str, str] = {}
    for old in {state.get("best_model_path"), *(state.get("best_k_models") or {})}:
        if old and Path(old).is_file() and Path(old).parent == Path(old_dir):
            target = Path(new_dir) / Path(old).name
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(old, target)
            moved[old] = str(target)
    if state.get("best_model_path") not in moved:
        return
    state.update(dirpath=new_dir, best_model_path=moved[state["best_model_path"]],
                 best_k_models={moved[k]: v for k, v in state["best_k_models"].items() if k in moved},
                 kth_best_model_path=moved.get(state.get("kth_best_model_path"), ""),
                 last_model_path="")


@dataclass
class FitSetup:
    """What ``fine_tune`` adds to its trainer: callbacks, a wrapped loader, a start checkpoint."""

    callbacks: list[pl.Callback]
    ckpt_path: str | None
    loader_wrapper: Any = None

    def prepare(self, datamodule: pl.LightningDataModule) -> None:
        """Make ``datamodule``'s training loader resumable (single process only)."""
        if self.loader_wrapper is None:
            return
        original = datamodule.train_dataloader
        holder = self.loader_wrapper

        def train_dataloader() -> ResumableLoader:
            holder.loader = original()
            return holder

        datamodule.train_dataloader = train_dataloader  # type: ignore[method-assign]


def fit_setup(trainer_cfg: Any, job: JobCheckpoints | None) -> FitSetup:
    """Callbacks and start checkpoint for the fit of ``job`` (nothing without one)."""
    if job is None:
        return FitSetup([], None)
    single = str(trainer_cfg.devices) in ("1", "auto") and "ddp" not in str(trainer_cfg.strategy)
    loader = ResumableLoader(torch.utils.data.DataLoader([])) if single else None
    every = getattr(trainer_cfg, "checkpoint_every_n_steps", None)
    callback = InterruptionCheckpoint(job, every, loader)
    start = job.resume_path()
    if start and loader is not None:
        loader.preload(start)
    if start:
        job.resumed_from = job.previous_run()
        log.info("resuming fit from %s (MLflow run %s)", start, job.resumed_from)
    return FitSetup([callback], start, loader)


__all__ = ["CKPT_NAME", "RESUMED_FROM_TAG", "FitSetup", "InterruptionCheckpoint", "JobCheckpoints",
           "ResumableLoader", "configure_job", "fit_setup"]
