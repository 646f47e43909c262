"""A Lightning callback for tests/scale/test_slurm.py (``VPCFRAME_TRAINER_CALLBACKS=slow_fit:SlowBatches``,
this folder on PYTHONPATH): each training batch ends with a sleep of ``$SLOW_BATCH_S`` seconds,
so that a tiny fit lasts long enough to meet its SLURM time limit."""

from __future__ import annotations

import os
import time

import pytorch_lightning as pl


class SlowBatches(pl.Callback):
    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx) -> None:
        time.sleep(float(os.environ.get("SLOW_BATCH_S", "0.5")))
