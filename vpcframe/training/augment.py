"""Batch augmentation on preprocessed float images ``(B, 3, H, W)``, in torch."""

from __future__ import annotations

import torch


def photometric_jitter(x: torch.Tensor, strength: float = 0.2) -> torch.Tensor:
    """Per-image random brightness (additive) and contrast (multiplicative) change of up to
    ``strength`` (in normalised units), so the classifier does not lock onto one weather."""
    b = x.shape[0]
    gain = 1.0 + (torch.rand(b, 1, 1, 1, device=x.device) * 2 - 1) * strength
    bias = (torch.rand(b, 1, 1, 1, device=x.device) * 2 - 1) * strength
    mean = x.mean(dim=(1, 2, 3), keepdim=True)
    return (x - mean) * gain + mean + bias


def random_shift(x: torch.Tensor, max_fraction: float = 0.06) -> torch.Tensor:
    """Shift the whole batch by the same random offset of up to ``max_fraction`` of the size,
    padding by edge replication (a cheap stand-in for small viewpoint changes)."""
    _, _, h, w = x.shape
    dy = int(torch.randint(-int(h * max_fraction), int(h * max_fraction) + 1, (1,)))
    dx = int(torch.randint(-int(w * max_fraction), int(w * max_fraction) + 1, (1,)))
    if dx == 0 and dy == 0:
        return x
    pad = (max(dx, 0), max(-dx, 0), max(dy, 0), max(-dy, 0))
    padded = torch.nn.functional.pad(x, pad, mode="replicate")
    # Padding before the content moves it by (+dy, +dx); crop back to (h, w) from the start.
    top, left = max(-dy, 0), max(-dx, 0)
    return padded[:, :, top : top + h, left : left + w]


def augment_batch(x: torch.Tensor) -> torch.Tensor:
    return random_shift(photometric_jitter(x))
