"""Stage 6: classify the test session (a plain inference loop) and score it with the metric
plugins."""

from __future__ import annotations

import contextlib
import logging

import numpy as np
import torch

from vpcframe.config.schema import TrainerConfig
from vpcframe.features.engine import inference_forward
from vpcframe.plugins.calls import plugin_call, plugin_identity
from vpcframe.plugins.contracts import EvalContext, Metric
from vpcframe.tracking import names
from vpcframe.training.data import PlaceDataModule
from vpcframe.training.module import PlaceClassifier

log = logging.getLogger(__name__)


def predict_test_logits(model: PlaceClassifier, datamodule: PlaceDataModule,
                        trainer_cfg: TrainerConfig) -> np.ndarray:
    """``(M, C)`` float32 logits of every test image, in session order.

    Evaluation runs in this process on one device, whatever strategy fitting used (a spawned
    DDP rank cannot hand logits back), without a logger: the metric plugins do the scoring.
    It is a plain loop over the test loader's batches (the model in eval mode, under
    ``torch.inference_mode``, autocast for a 16-bit precision): the same forward as
    ``Trainer.test`` with :meth:`PlaceClassifier.test_step`, without a second Trainer, run by
    ``trainer.inference_engine`` (:mod:`vpcframe.features.engine`: ONNX Runtime on a CPU, when
    installed, for 512 test images or more).
    """
    device = inference_device(trainer_cfg.accelerator)
    loader = datamodule.test_dataloader()
    n = len(datamodule.test_set)
    was_training = model.training
    model.to(device).eval()
    out: np.ndarray | None = None
    seen = np.zeros(n, dtype=bool)
    network, forward = model.network(), None
    try:
        with torch.inference_mode(), _autocast(device, trainer_cfg.precision):
            for images, _, index in loader:
                x = model.network_input(images.to(device, non_blocking=True))
                if forward is None:
                    forward = inference_forward(network, x, trainer_cfg.inference_engine, n,
                                                device, trainer_cfg.precision, "the classifier")
                logits = forward.run(x).numpy()
                if out is None:
                    out = np.empty((n, logits.shape[1]), dtype=np.float32)
                rows = index.numpy()
                out[rows] = logits
                seen[rows] = True
    finally:
        model.train(was_training)
    if out is None or not seen.all():
        raise RuntimeError("the test loop produced no logits" if out is None else
                           f"the test loop missed {int((~seen).sum())} of {n} test images")
    model.test_logits = out
    return out


def inference_device(accelerator: str) -> torch.device:
    """The device test inference runs on for ``trainer.accelerator`` (``cpu``; ``gpu``/``cuda``
    and ``auto`` use the first CUDA device when there is one, ``mps`` Apple's GPU)."""
    name = str(accelerator).lower()
    if name in ("gpu", "cuda", "auto") and torch.cuda.is_available():
        return torch.device("cuda", 0)
    mps = getattr(torch.backends, "mps", None)
    if name in ("mps", "auto") and mps is not None and mps.is_available():
        return torch.device("mps")
    return torch.device("cpu")


def _autocast(device: torch.device, precision: str):
    precision = str(precision)
    if precision.startswith(("16", "bf16")):  # 16-mixed, bf16-mixed, and the "-true" ones
        dtype = torch.bfloat16 if precision.startswith("bf16") else torch.float16
        return torch.autocast(device_type=device.type, dtype=dtype)
    return contextlib.nullcontext()


def score(metrics: dict[str, Metric], ctx: EvalContext) -> dict[str, float]:
    """All metric values, keyed ``test/<key>``. Two metrics giving the same key is an error.

    A value that is not a real number (a string, ``None``, an array) is left out with one
    warning naming the plugin (name and distribution) and the key; the other values are kept
    and the run goes on (docs/RELIABILITY.md: "a metric returning a string").
    """
    values: dict[str, float] = {}
    for name, metric in metrics.items():
        with plugin_call(metric, "compute(ctx)"):
            computed = metric.compute(ctx)
        for key, value in computed.items():
            full = f"{names.TEST_PREFIX}{key}"
            if full in values:
                raise RuntimeError(f"metric {name!r} produced {full!r}, which another metric "
                                   f"already produced")
            number = _as_number(value)
            if number is None:
                _, plugin, dist = plugin_identity(metric)
                log.warning("metric plugin %r (%s) returned %s = %.60r, not a number: left out, "
                            "the other metrics are kept", plugin, dist, full, value)
                continue
            values[full] = number
    return values


def _as_number(value: object) -> float | None:
    """``value`` as a float if it is a real number (a 0-d or 1-element array too), else None."""
    if isinstance(value, (bool, str, bytes)) or value is None:
        return None
    try:
        return float(value)  # numbers, numpy scalars, 1-element tensors
    except (TypeError, ValueError):
        return None
