"""Stage 6: classify the test session (Lightning test) and score it with the metric plugins."""

from __future__ import annotations

import numpy as np
import pytorch_lightning as pl

from vpcframe.config.schema import TrainerConfig
from vpcframe.plugins.calls import plugin_call
from vpcframe.plugins.contracts import EvalContext, Metric
from vpcframe.training.data import PlaceDataModule
from vpcframe.training.module import PlaceClassifier


def predict_test_logits(model: PlaceClassifier, datamodule: PlaceDataModule,
                        trainer_cfg: TrainerConfig) -> np.ndarray:
    """``(M, C)`` float32 logits of every test image, in session order.

    Evaluation runs in this process on one device, whatever strategy fitting used (a spawned
    DDP rank cannot hand logits back), without a logger: the metric plugins do the scoring.
    """
    trainer = pl.Trainer(
        accelerator=trainer_cfg.accelerator, devices=1, precision=trainer_cfg.precision,
        logger=False, enable_checkpointing=False, enable_model_summary=False,
        enable_progress_bar=trainer_cfg.enable_progress_bar,
    )
    trainer.test(model, datamodule=datamodule, verbose=False)
    if model.test_logits is None:
        raise RuntimeError("the test loop produced no logits")
    return model.test_logits


def score(metrics: dict[str, Metric], ctx: EvalContext) -> dict[str, float]:
    """All metric values, keyed ``test/<key>``. Two metrics giving the same key is an error."""
    values: dict[str, float] = {}
    for name, metric in metrics.items():
        with plugin_call(metric, "compute(ctx)"):
            computed = metric.compute(ctx)
        for key, value in computed.items():
            full = f"test/{key}"
            if full in values:
                raise RuntimeError(f"metric {name!r} produced {full!r}, which another metric "
                                   f"already produced")
            values[full] = float(value)
    return values
