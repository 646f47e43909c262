"""Torch modules of the classical ``colorhist`` extractor: colour histograms and a small CNN."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from vpcframe.extractors.preprocess import denormalize_images


def rgb_to_hsv(rgb: torch.Tensor) -> torch.Tensor:
    """``(B, 3, H, W)`` RGB in [0, 1] → ``(B, 3, H, W)`` HSV, each channel in [0, 1]
    (hue as a fraction of a turn, 0 for grey pixels), the same as :func:`colorsys.rgb_to_hsv`."""
    r, g, b = rgb.unbind(1)
    maxc = rgb.amax(1)
    minc = rgb.amin(1)
    delta = maxc - minc
    chromatic = delta > 0
    safe = torch.where(chromatic, delta, torch.ones_like(delta))
    rc, gc, bc = (maxc - r) / safe, (maxc - g) / safe, (maxc - b) / safe
    hue = torch.where(maxc == r, bc - gc, torch.where(maxc == g, 2.0 + rc - bc, 4.0 + gc - rc))
    hue = torch.where(chromatic, torch.remainder(hue / 6.0, 1.0), torch.zeros_like(hue))
    sat = torch.where(maxc > 0, delta / torch.where(maxc > 0, maxc, torch.ones_like(maxc)),
                      torch.zeros_like(maxc))
    return torch.stack([hue, sat, maxc], dim=1)


def rgb_identity(rgb: torch.Tensor) -> torch.Tensor:
    return rgb


#: The colour spaces (name → conversion of ``(B, 3, H, W)`` RGB in [0, 1]) and norms (name → the
#: order of the vector norm) :class:`ColorHistogram` implements; ``extractor.color_space`` and
#: ``extractor.norm`` are validated against the same names by
#: :class:`~vpcframe.extractors.colorhist.ColorHistConfig` (tests/extractors/test_colorhist.py).
COLOR_CONVERSIONS = {"hsv": rgb_to_hsv, "rgb": rgb_identity}
NORM_ORDERS = {"l1": 1, "l2": 2}


class ColorHistogram(nn.Module):
    """Joint colour histogram over a ``grid`` × ``grid`` spatial layout.

    Input: ``(B, 3, H, W)`` images normalised with ``mean``/``std`` (the extractor's
    preprocessing; the module undoes it). Each pixel falls in one of
    ``bins[0] * bins[1] * bins[2]`` joint bins of its colour (HSV or RGB, channels in [0, 1],
    split into equal intervals) and in one of ``grid²`` cells (row-major). Output:
    ``(B, grid² · prod(bins))`` float32, cell-major, normalised so the whole vector has unit
    L1 norm (a distribution; each cell sums to ``1 / grid²``) or unit L2 norm.
    """

    def __init__(
        self,
        mean: Sequence[float],
        std: Sequence[float],
        color_space: str = "hsv",
        bins: Sequence[int] = (8, 4, 4),
        grid: int = 1,
        norm: str = "l1",
    ) -> None:
        super().__init__()
        if color_space not in COLOR_CONVERSIONS:
            raise ValueError(f"color_space must be one of {tuple(COLOR_CONVERSIONS)}, got {color_space!r}")
        if norm not in NORM_ORDERS:
            raise ValueError(f"norm must be one of {tuple(NORM_ORDERS)}, got {norm!r}")
        if len(bins) != 3 or min(bins) < 1 or grid < 1:
            raise ValueError(f"need three bin counts >= 1 and grid >= 1, got {bins}, {grid}")
        self.mean, self.std = tuple(mean), tuple(std)
        self.color_space, self.norm = color_space, norm
        self.bins, self.grid = tuple(int(b) for b in bins), int(grid)
        self.n_bins = self.bins[0] * self.bins[1] * self.bins[2]

    @property
    def out_dim(self) -> int:
        return self.grid * self.grid * self.n_bins

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, _, h, w = x.shape
        colours = COLOR_CONVERSIONS[self.color_space](denormalize_images(x.float(), self.mean, self.std))
        joint = torch.zeros((b, h, w), dtype=torch.long, device=x.device)
        for channel, n in enumerate(self.bins):
            index = (colours[:, channel] * n).long().clamp_(0, n - 1)
            joint = joint * n + index
        rows = torch.arange(h, device=x.device) * self.grid // h
        cols = torch.arange(w, device=x.device) * self.grid // w
        cell = rows[:, None] * self.grid + cols[None, :]
        flat = (cell * self.n_bins + joint).view(b, -1)
        counts = torch.zeros((b, self.out_dim), dtype=torch.float32, device=x.device)
        counts.scatter_add_(1, flat, torch.ones_like(flat, dtype=torch.float32))
        return counts / torch.linalg.vector_norm(counts, ord=NORM_ORDERS[self.norm], dim=1, keepdim=True)


class SmallConvNet(nn.Module):
    """A small randomly initialised CNN: ``stages`` × (3×3 conv → BN → ReLU → 2×2 max-pool),
    widths ``width · 2^i``, then global average pooling.

    Input ``(B, 3, H, W)`` with ``H, W >= 2^stages``; output ``(B, width · 2^(stages-1))``.
    Parameter names: ``features.<i>.0`` (conv) and ``features.<i>.1`` (BN) of stage ``i``.
    """

    def __init__(self, width: int = 16, stages: int = 4) -> None:
        super().__init__()
        blocks = []
        c_in = 3
        for i in range(stages):
            c_out = width * 2**i
            blocks.append(nn.Sequential(
                nn.Conv2d(c_in, c_out, 3, padding=1, bias=False),
                nn.BatchNorm2d(c_out),
                nn.ReLU(inplace=True),
                nn.MaxPool2d(2),
            ))
            c_in = c_out
        self.features = nn.Sequential(*blocks)
        self.pool = nn.AdaptiveAvgPool2d(1)
        self.out_dim = c_in

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.flatten(self.pool(self.features(x)), 1)
