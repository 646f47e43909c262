"""Image preprocessing shared by the extractors: uint8 HWC batches → normalised float NCHW.

Every extractor's :meth:`~vpcframe.plugins.contracts.Extractor.preprocess` is one call of
:func:`normalize_images` with its own size, mean and std; the pipeline never hard-codes these.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

if TYPE_CHECKING:  # torch is imported where it is used: plugin modules stay light to import
    import torch

#: ImageNet channel statistics (RGB, on images scaled to [0, 1]) used by torchvision and the
#: EfficientNet-Lite weights.
IMAGENET_MEAN: tuple[float, float, float] = (0.485, 0.456, 0.406)
IMAGENET_STD: tuple[float, float, float] = (0.229, 0.224, 0.225)

#: How :func:`normalize_images` resizes images whose side differs from the target size.
RESIZE_MODE = "bilinear-antialias"


def as_uint8_batch(images: Any) -> torch.Tensor:
    """Return ``images`` as a ``(B, H, W, 3)`` uint8 torch tensor (numpy arrays are wrapped,
    not copied where possible); raise :class:`ValueError` for another shape or dtype."""
    import torch

    if isinstance(images, np.ndarray):
        images = torch.from_numpy(np.ascontiguousarray(images))
    if not isinstance(images, torch.Tensor):
        raise ValueError(f"images must be a torch tensor or numpy array, got {type(images).__name__}")
    if images.dtype != torch.uint8 or images.ndim != 4 or images.shape[-1] != 3:
        raise ValueError(
            f"images must be a (B, H, W, 3) uint8 tensor, got {tuple(images.shape)} {images.dtype}"
        )
    return images


def normalize_images(
    images: Any,
    size: int,
    mean: Sequence[float] = IMAGENET_MEAN,
    std: Sequence[float] = IMAGENET_STD,
    channels_last: bool = False,
) -> torch.Tensor:
    """Turn uint8 RGB images into the float input of a network.

    Args:
        images: ``(B, H, W, 3)`` uint8 torch tensor (or numpy array), values 0..255, on any
            device; the output is on the same device.
        size: side in pixels of the output; images whose ``H`` or ``W`` differs are resized to
            ``size`` × ``size`` (bilinear with antialiasing; the aspect ratio is not kept).
        mean, std: per-channel statistics of images scaled to [0, 1].
        channels_last: lay the output out in NHWC memory (same shape and values), the layout
            oneDNN's CPU convolutions are fastest on; written in the one conversion pass, so a
            CNN gets it without a second copy.

    Returns:
        ``(B, 3, size, size)`` float32 tensor ``(images / 255 - mean) / std``, contiguous, or
        contiguous in ``torch.channels_last`` with ``channels_last``.
    """
    import torch
    import torch.nn.functional as F

    batch = as_uint8_batch(images)
    layout = torch.channels_last if channels_last else torch.contiguous_format
    # One pass to a float copy in the wanted layout, then in-place scale and shift on that copy.
    x = batch.permute(0, 3, 1, 2).to(torch.float32, memory_format=layout)
    if x.shape[-2:] != (size, size):
        x = F.interpolate(x, size=(size, size), mode="bilinear", antialias=True, align_corners=False)
        x = x.contiguous(memory_format=layout)
    # (x / 255 - mean) / std  ==  x * (1 / (255 std)) + (-mean / std)
    mean_t = torch.tensor(mean, dtype=torch.float32, device=x.device)
    std_t = torch.tensor(std, dtype=torch.float32, device=x.device)
    scale, shift = 1.0 / (255.0 * std_t), -mean_t / std_t
    if channels_last:
        # In NHWC memory the channel is the fastest-moving index: a per-channel factor broadcast
        # over that dimension of 3 does not vectorise, one tiled along the flattened pixels
        # does (2x faster; the same products and sums, so the same values).
        pixels = x.permute(0, 2, 3, 1).view(x.shape[0], size * size * 3)
        pixels.mul_(scale.repeat(size * size)).add_(shift.repeat(size * size))
        return x
    return x.mul_(scale.view(1, 3, 1, 1)).add_(shift.view(1, 3, 1, 1))


def denormalize_images(
    x: torch.Tensor, mean: Sequence[float] = IMAGENET_MEAN, std: Sequence[float] = IMAGENET_STD
) -> torch.Tensor:
    """Inverse of :func:`normalize_images` (without the resize): ``(B, 3, H, W)`` normalised
    floats → ``(B, 3, H, W)`` float32 RGB in [0, 1] (clamped)."""
    import torch

    mean_t = torch.tensor(mean, dtype=x.dtype, device=x.device).view(1, 3, 1, 1)
    std_t = torch.tensor(std, dtype=x.dtype, device=x.device).view(1, 3, 1, 1)
    return (x * std_t + mean_t).clamp_(0.0, 1.0)
