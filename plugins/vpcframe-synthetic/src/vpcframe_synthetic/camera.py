"""The pinhole camera of the synthetic robot (a forward-looking camera like NCLT's Cam5)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Camera:
    """A level pinhole camera.

    Attributes:
        width, height: image size in pixels (upright).
        hfov_deg: horizontal field of view in degrees (0 < hfov < 180).
        height_m: height of the optical centre above the ground in metres.
        horizon: row of the horizon as a fraction of the image height from the top (0.5 =
            level camera; smaller shows more ground).
    """

    width: int = 128
    height: int = 128
    hfov_deg: float = 70.0
    height_m: float = 1.5
    horizon: float = 0.58

    @property
    def focal_px(self) -> float:
        """Focal length in pixels."""
        return 0.5 * self.width / math.tan(math.radians(self.hfov_deg) / 2)

    def column_slopes(self) -> np.ndarray:
        """``(W,)`` lateral offset per unit forward distance of each pixel column's centre ray
        (negative left of centre)."""
        return (np.arange(self.width) + 0.5 - 0.5 * self.width) / self.focal_px

    def row_slopes(self) -> np.ndarray:
        """``(H,)`` height per unit forward distance of each pixel row's centre (positive above
        the horizon)."""
        return (self.horizon * self.height - (np.arange(self.height) + 0.5)) / self.focal_px
