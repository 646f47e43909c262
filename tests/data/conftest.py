"""Shared fixtures of the data tests: small NCLT-layout trees and recognisable images.

``nclt_tree`` (a factory) writes a tree in the real NCLT layout with
:mod:`vpcframe.data.nclt_layout`'s writers: JPEG-compressed TIFFs stored rotated, a headerless
7-column ground truth with NaN rows at its start, and images before and after the ground-truth
time range. Every upright image is :func:`quadrant_image` with its own index, so a test can
tell orientation and identity back from the decoded pixels (:func:`decoded_index`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from vpcframe.data import nclt_layout

#: Upright quadrant colours: top-left red, top-right green, bottom-left blue; the bottom-right
#: quadrant is grey at a level that encodes the image index.
QUADRANT_COLOURS = {"tl": (230, 20, 20), "tr": (20, 230, 20), "bl": (20, 20, 230)}
T0_US = 1_333_000_000_000_000  # an NCLT-scale utime (2012)


def grey_level(index: int) -> int:
    """Grey level of image ``index``'s bottom-right quadrant (distinct for index 0..19)."""
    return 30 + 10 * (index % 20)


def quadrant_image(height: int, width: int, index: int = 0) -> np.ndarray:
    """An upright ``(height, width, 3)`` uint8 image with four distinct quadrants."""
    img = np.empty((height, width, 3), dtype=np.uint8)
    h, w = height // 2, width // 2
    img[:h, :w] = QUADRANT_COLOURS["tl"]
    img[:h, w:] = QUADRANT_COLOURS["tr"]
    img[h:, :w] = QUADRANT_COLOURS["bl"]
    img[h:, w:] = grey_level(index)
    return img


def quadrant_means(img: np.ndarray) -> dict[str, np.ndarray]:
    """Mean colour of the central part of each quadrant of a ``(H, W, 3)`` image."""
    h, w = img.shape[0], img.shape[1]
    qh, qw = max(1, h // 8), max(1, w // 8)
    centres = {"tl": (h // 4, w // 4), "tr": (h // 4, 3 * w // 4), "bl": (3 * h // 4, w // 4),
               "br": (3 * h // 4, 3 * w // 4)}
    return {k: img[r - qh:r + qh, c - qw:c + qw].reshape(-1, 3).mean(axis=0).astype(float)
            for k, (r, c) in centres.items()}


def assert_upright(img: np.ndarray, tol: float = 25.0) -> None:
    """Fail unless ``img`` shows the quadrant pattern the right way up."""
    means = quadrant_means(img)
    for key, colour in QUADRANT_COLOURS.items():
        assert np.abs(means[key] - colour).max() < tol, (key, means[key], colour)


def decoded_index(img: np.ndarray) -> int:
    """The image index encoded in the bottom-right grey level of a decoded upright image."""
    level = quadrant_means(img)["br"].mean()
    return int(round((level - 30) / 10))


@dataclass
class NcltTree:
    """What :func:`write_nclt_tree` wrote.

    Attributes:
        root: the tree's root folder.
        date, camera: the session written.
        image_utime: ``(n_images,)`` int64, every image written (sorted).
        image_paths: the TIFF of each.
        inside: ``(n_images,)`` bool, images within the ground-truth time range.
        gt_rows: ``(R, 7)`` the ground-truth table written (NaN rows included).
        speed: metres per second along x; ``x(t) = speed * (t - T0) / 1e6``, ``y = 0``.
        yaw0, yaw_rate: ``yaw(t) = wrap(yaw0 + yaw_rate * (t - T0) / 1e6)``.
    """

    root: Path
    date: str
    camera: int
    image_utime: np.ndarray
    image_paths: list[Path]
    inside: np.ndarray
    gt_rows: np.ndarray
    speed: float
    yaw0: float
    yaw_rate: float

    def true_x(self, utime: np.ndarray) -> np.ndarray:
        return self.speed * (np.asarray(utime) - T0_US) / 1e6

    def true_yaw(self, utime: np.ndarray) -> np.ndarray:
        return self.yaw0 + self.yaw_rate * (np.asarray(utime) - T0_US) / 1e6


def write_nclt_tree(
    root: Path,
    date: str = "2012-03-31",
    camera: int = 5,
    n_images: int = 12,
    n_before: int = 2,
    n_after: int = 1,
    image_hw: tuple[int, int] = (40, 32),
    n_nan_rows: int = 3,
    speed: float = 2.0,
    yaw0: float = np.pi - 0.3,
    yaw_rate: float = 0.25,
) -> NcltTree:
    """Write one NCLT session: ``n_images`` images at 5 Hz (upright ``image_hw`` = (H, W),
    stored rotated), ground truth at 20 Hz covering all but the first ``n_before`` and the
    last ``n_after`` images, preceded by ``n_nan_rows`` NaN rows. The robot drives along x at
    ``speed`` m/s while yaw turns at ``yaw_rate`` rad/s from ``yaw0`` (crossing +π by default)."""
    period = 200_000
    utime = T0_US + np.arange(n_images, dtype=np.int64) * period
    inside = np.zeros(n_images, dtype=bool)
    inside[n_before:n_images - n_after] = True
    t_start = utime[n_before] - 30_000  # ground truth starts between two images ...
    t_stop = utime[n_images - n_after - 1] + 30_000  # ... and stops before the next one
    gt_t = np.arange(t_start, t_stop + 1, 50_000, dtype=np.int64)
    sec = (gt_t - T0_US) / 1e6
    yaw = np.angle(np.exp(1j * (yaw0 + yaw_rate * sec)))  # stored wrapped to (-pi, pi]
    rows = np.column_stack([gt_t, speed * sec, np.zeros_like(sec), np.full_like(sec, -0.5),
                            np.zeros_like(sec), np.zeros_like(sec), yaw]).astype(np.float64)
    nan_rows = np.full((n_nan_rows, 7), np.nan)
    nan_rows[:, 0] = t_start - 50_000 * np.arange(n_nan_rows, 0, -1)  # NaN poses, valid times
    rows = np.vstack([nan_rows, rows])
    nclt_layout.write_groundtruth(root, date, rows)
    paths = [
        nclt_layout.write_camera_image(root, date, camera, int(t), quadrant_image(*image_hw, i))
        for i, t in enumerate(utime)
    ]
    return NcltTree(Path(root), date, camera, utime, paths, inside, rows, speed, yaw0, yaw_rate)


@pytest.fixture
def nclt_tree(tmp_path: Path):
    """Factory: ``nclt_tree(date=..., **kwargs)`` writes a session under ``tmp_path/"nclt"``
    (several calls with different dates share the root) and returns its :class:`NcltTree`."""
    root = tmp_path / "nclt"

    def make(**kwargs) -> NcltTree:
        return write_nclt_tree(root, **kwargs)

    return make


@pytest.fixture
def quadrant_helpers() -> SimpleNamespace:
    """The image helpers, for tests in other files (conftest is not importable):
    ``quadrant_image``, ``assert_upright``, ``decoded_index``, ``grey_level``."""
    return SimpleNamespace(quadrant_image=quadrant_image, assert_upright=assert_upright,
                           decoded_index=decoded_index, grey_level=grey_level)
