"""Batched descriptor extraction (no caching; see :mod:`vpcframe.features.cache`)."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from tqdm.auto import tqdm

from vpcframe.features.batching import batch_loader, check_batching
from vpcframe.features.engine import check_engine, inference_forward
from vpcframe.plugins.calls import plugin_call
from vpcframe.plugins.contracts import Extractor


def resolve_device(device: Any = None) -> torch.device:
    """``None`` → CUDA when available, else CPU; otherwise ``torch.device(device)``."""
    if device is None:
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(device)


def extract_descriptors(
    extractor: Extractor,
    images: np.ndarray,
    batch_size: int = 32,
    num_workers: int = 0,
    progress: bool = True,
    device: Any = None,
    desc: str | None = None,
    channels_last: bool = True,
    engine: str = "auto",
) -> np.ndarray:
    """Run the extractor's descriptor model over every image.

    The model gets ``extractor.preprocess(batch)``; with ``channels_last`` a 4-d input is
    handed over in NHWC memory (same shape and values), on which oneDNN's CPU convolutions run
    1.5-1.9x faster than on contiguous NCHW (``bench/extract.md``). The built-in extractors'
    ``preprocess`` already returns that layout (then nothing is copied). Descriptors then differ
    from an NCHW forward pass at float rounding (~1e-6 relative), which is why the memory format
    is part of the feature-cache key (:func:`vpcframe.features.cache.key_inputs`).

    Args:
        extractor: gives ``preprocess`` and ``build_descriptor_model``.
        images: ``(N, H, W, 3)`` uint8 (a memmap is read batch by batch).
        batch_size: images per forward pass (>= 1).
        num_workers: DataLoader worker processes reading batches ahead (0: in this process).
        progress: show a tqdm bar (images/s).
        device: where the model runs (``None``: CUDA if available, else CPU).
        desc: label of the progress bar.
        channels_last: hand the model NHWC memory (``False``: the preprocessed tensor as is).
        engine: ``auto``, ``torch`` or ``onnxruntime`` (:mod:`vpcframe.features.engine`; ONNX
            Runtime's descriptors agree with torch's to ~1e-6).

    Returns:
        ``(N, D)`` float32 descriptors, ``D = extractor.descriptor_dim``, row ``i`` for image ``i``.

    Raises:
        ValueError: bad ``batch_size``/``num_workers``; RuntimeError: the model returned another
        shape or non-finite values.
    """
    check_batching(batch_size, num_workers)
    check_engine(engine)
    n, dim = len(images), int(extractor.descriptor_dim)
    out = np.empty((n, dim), dtype=np.float32)
    if n == 0:
        return out
    dev = resolve_device(device)
    with plugin_call(extractor, "build_descriptor_model()"):
        model = extractor.build_descriptor_model().to(dev).eval()
    loader = batch_loader(images, batch_size, num_workers, pin_memory=dev.type == "cuda")
    start, forward = 0, None
    with torch.inference_mode(), tqdm(total=n, desc=desc or "features", unit="img",
                                      disable=not progress, leave=False) as bar:
        for batch in loader:
            with plugin_call(extractor, "extract: preprocess(images) and the descriptor model"):
                x = extractor.preprocess(batch.to(dev, non_blocking=True))
                if channels_last and x.dim() == 4:
                    x = x.contiguous(memory_format=torch.channels_last)
                if forward is None:
                    forward = inference_forward(model, x, engine, n, dev,
                                                what=f"{type(extractor).__name__}'s descriptor model")
                y = forward.run(x)
            b = len(batch)
            if tuple(y.shape) != (b, dim):
                raise RuntimeError(
                    f"{type(extractor).__name__}'s descriptor model returned {tuple(y.shape)} "
                    f"for a batch of {b}; expected ({b}, {dim})"
                )
            out[start:start + b] = y.numpy()
            start += b
            bar.update(b)
    if not np.isfinite(out).all():
        bad = int((~np.isfinite(out)).any(axis=1).sum())
        raise RuntimeError(f"{type(extractor).__name__} produced non-finite descriptors for {bad} images")
    return out
