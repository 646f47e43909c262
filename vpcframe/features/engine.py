"""Inference engines for the forward passes that need no gradient (descriptors, test logits).

On a CPU, ONNX Runtime runs EfficientNet-Lite0 at 128² ~3× faster than eager torch (it folds
each batch norm and ReLU6 into its convolution; ``bench/inference.md``). The module is exported
once per call site (~1-3 s), its output checked against torch's on the first batch, and torch is
used instead, with one warning line, when ``onnxruntime`` is not installed, the export fails or
the outputs disagree.

``trainer.inference_engine``: ``auto`` (ONNX Runtime for a 32-bit CPU forward of a
convolutional network over at least :data:`AUTO_MIN_IMAGES` images, when it is installed; else
torch), ``torch`` or ``onnxruntime`` (an error when it cannot be used).

The export is torch's TorchScript-based ONNX exporter (``dynamo=False``: ~1-3 s, where the
``torch.export``-based one takes ~7-18 s for the same network). torch calls it deprecated; the
day it is gone, ``auto`` falls back to torch with the warning line.
"""

from __future__ import annotations

import io
import logging
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

if TYPE_CHECKING:
    import torch

log = logging.getLogger(__name__)

ENGINES = ("auto", "torch", "onnxruntime")
#: ``auto`` exports only for this many images or more: below it, the export (~1-3 s) costs more
#: than ONNX Runtime saves (``bench/inference.md``).
AUTO_MIN_IMAGES = 512
#: Largest accepted |onnx - torch| on the check batch, relative to max(1, max |torch|).
TOLERANCE = 1e-4


class EngineUnavailable(RuntimeError):
    """``trainer.inference_engine=onnxruntime`` was asked for and cannot be used."""


@dataclass
class Forward:
    """A no-grad forward of a module on float input ``(B, C, H, W)``: ``run(x)`` returns
    ``(B, D)`` float32 on the CPU. ``engine`` names what runs it (``torch`` / ``onnxruntime``)."""

    run: Callable[["torch.Tensor"], "torch.Tensor"]
    engine: str


def onnxruntime_available() -> bool:
    """Whether ``onnxruntime`` and ``onnx`` (torch's exporter writes with it) are installed."""
    import importlib.util

    return all(importlib.util.find_spec(m) is not None for m in ("onnxruntime", "onnx"))


def check_engine(engine: str) -> None:
    if engine not in ENGINES:
        raise ValueError(f"trainer.inference_engine must be one of {', '.join(ENGINES)}, got {engine!r}")


def resolve_engine(engine: str, module: "torch.nn.Module", n_images: int,
                   device: "torch.device", precision: str = "32-true") -> str:
    """The engine ``engine`` means for ``n_images`` through ``module`` on ``device``."""
    check_engine(engine)
    if engine != "auto":
        return engine
    from torch import nn

    worth_it = (device.type == "cpu" and str(precision).startswith("32")
                and n_images >= AUTO_MIN_IMAGES
                and any(isinstance(m, nn.Conv2d) for m in module.modules()))
    return "onnxruntime" if worth_it and onnxruntime_available() else "torch"


def _torch_forward(module: "torch.nn.Module") -> Forward:
    def run(x):
        return module(x).float().cpu()

    return Forward(run, "torch")


def _onnx_session(module: "torch.nn.Module", example: "torch.Tensor"):
    import onnxruntime as ort
    import torch

    buffer = io.BytesIO()
    with warnings.catch_warnings(), torch.no_grad():
        warnings.simplefilter("ignore")  # the TorchScript exporter's deprecation and tracer notes
        torch.onnx.export(module, (example.contiguous(),), buffer, input_names=["x"],
                          output_names=["y"], dynamic_axes={"x": {0: "batch"}, "y": {0: "batch"}},
                          opset_version=17, dynamo=False)
    options = ort.SessionOptions()
    options.intra_op_num_threads = torch.get_num_threads()
    options.inter_op_num_threads = 1
    # No busy-waiting between batches: the loader and a parallel job's threads get the cores.
    options.add_session_config_entry("session.intra_op.allow_spinning", "0")
    options.log_severity_level = 3
    return ort.InferenceSession(buffer.getvalue(), options, providers=["CPUExecutionProvider"])


def _onnx_forward(module: "torch.nn.Module", example: "torch.Tensor") -> Forward:
    import numpy as np
    import torch

    session = _onnx_session(module, example)

    def run(x):
        array = np.ascontiguousarray(x.detach().float().cpu().numpy())
        return torch.from_numpy(session.run(None, {"x": array})[0])

    with torch.inference_mode():
        want = module(example).float().cpu()
    got = run(example)
    if got.shape != want.shape:
        raise RuntimeError(f"ONNX Runtime returned {tuple(got.shape)}, torch {tuple(want.shape)}")
    err = float((got - want).abs().max())
    scale = max(1.0, float(want.abs().max()))
    if not err <= TOLERANCE * scale:
        raise RuntimeError(f"ONNX Runtime's output differs from torch's by {err:.3g} "
                           f"(> {TOLERANCE * scale:.3g})")
    return Forward(run, "onnxruntime")


def inference_forward(module: "torch.nn.Module", example: "torch.Tensor", engine: str,
                      n_images: int, device: "torch.device", precision: str = "32-true",
                      what: str = "the model") -> Forward:
    """A :class:`Forward` of ``module`` (in eval mode, on ``device``) for ``n_images`` inputs
    like ``example`` (a real first batch, ``(B, C, H, W)`` float, on ``device``).

    Raises:
        ValueError: unknown ``engine``. EngineUnavailable: ``engine="onnxruntime"`` and
        ONNX Runtime is missing, fails to export ``module`` or disagrees with torch.
    """
    module.eval()  # a container built for the call (Sequential) starts in training mode
    chosen = resolve_engine(engine, module, n_images, device, precision)
    log.debug("%s runs on %s", what, chosen)
    if chosen == "torch":
        return _torch_forward(module)
    if not onnxruntime_available():
        raise EngineUnavailable("trainer.inference_engine=onnxruntime needs onnxruntime and onnx: "
                                "pip install onnxruntime onnx (or trainer.inference_engine=torch)")
    try:
        return _onnx_forward(module, example)
    except Exception as exc:  # any exporter or runtime failure: torch computes the same
        first = str(exc).splitlines()[0][:200] if str(exc).strip() else type(exc).__name__
        if engine == "onnxruntime":
            raise EngineUnavailable(f"ONNX Runtime cannot run {what}: {first} "
                                    "(trainer.inference_engine=torch runs it on torch)") from exc
        log.warning("ONNX Runtime cannot run %s (%s); using torch", what, first)
        return _torch_forward(module)
