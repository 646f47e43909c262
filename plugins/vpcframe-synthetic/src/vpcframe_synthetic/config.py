"""``SyntheticConfig``: the ``dataset=synthetic`` parameters, validated up front."""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime
from typing import Optional

from vpcframe.api import DatasetConfig, check_choice, check_int, check_optional_int, check_real
from vpcframe_synthetic.presets import PRESETS, WorldPreset
from vpcframe_synthetic.weather import WEATHERS

#: Bounds of the rendered image side (pixels).
MIN_RENDER_PX, MAX_RENDER_PX = 16, 2048


def _date(name: str, value: object) -> str:
    try:
        datetime.strptime(str(value), "%Y-%m-%d")
    except ValueError:
        raise ValueError(f"dataset.{name} must be a date YYYY-MM-DD, got {value!r}") from None
    if not isinstance(value, str) or len(value) != 10:
        raise ValueError(f"dataset.{name} must be a date YYYY-MM-DD, got {value!r}")
    return value


@dataclass
class SyntheticConfig(DatasetConfig):
    """Config of ``dataset=synthetic``: a procedural campus driven twice.

    Attributes:
        preset: world size, ``tiny`` | ``default`` | ``nclt_scale`` (see ``presets.py``).
        world_seed: seed of the campus, the routes and the camera noise.
        render_width, render_height: size of the rendered (upright) images in pixels; the
            loader resizes them to the extractor's square input.
        hfov_deg: horizontal field of view of the camera (degrees).
        train_date, test_date: session dates (folder names, ``YYYY-MM-DD``, distinct).
        train_weather, test_weather: weather presets (``cloudy_bare``, ``sunny_foliage``,
            ``snow_bare``, ``dusk_foliage``).
        train_images, test_images, blocks_x, blocks_y: optional overrides of the preset's
            sizes (``None`` keeps the preset's).
        camera_hz: optional override of the preset's image rate (Hz of simulated time).
        gt_hz: ground-truth rate in Hz (above the image rate, like NCLT's ~100 Hz).
        jpeg_quality: JPEG quality of the stored TIFFs (1..100).
    """

    preset: str = "default"
    world_seed: int = 0
    render_width: int = 128
    render_height: int = 128
    hfov_deg: float = 70.0
    train_date: str = "2012-03-31"
    test_date: str = "2012-08-04"
    train_weather: str = "cloudy_bare"
    test_weather: str = "sunny_foliage"
    train_images: Optional[int] = None
    test_images: Optional[int] = None
    blocks_x: Optional[int] = None
    blocks_y: Optional[int] = None
    camera_hz: Optional[float] = None
    gt_hz: float = 100.0
    jpeg_quality: int = 90

    def __post_init__(self) -> None:
        check_choice("dataset.preset", self.preset, sorted(PRESETS))
        check_int("dataset.world_seed", self.world_seed, 0)
        check_int("dataset.render_width", self.render_width, MIN_RENDER_PX, MAX_RENDER_PX)
        check_int("dataset.render_height", self.render_height, MIN_RENDER_PX, MAX_RENDER_PX)
        self.hfov_deg = check_real("dataset.hfov_deg", self.hfov_deg, 10.0, 150.0,
                                   low_open=True, high_open=True)
        _date("train_date", self.train_date)
        _date("test_date", self.test_date)
        if self.train_date == self.test_date:
            raise ValueError(
                f"dataset.train_date and dataset.test_date must differ (both {self.train_date!r}):"
                " each session is stored under its date")
        check_choice("dataset.train_weather", self.train_weather, sorted(WEATHERS))
        check_choice("dataset.test_weather", self.test_weather, sorted(WEATHERS))
        for name in ("train_images", "test_images"):
            check_optional_int(f"dataset.{name}", getattr(self, name), 10)
        for name in ("blocks_x", "blocks_y"):
            check_optional_int(f"dataset.{name}", getattr(self, name), 1, 40)
        if self.camera_hz is not None:
            self.camera_hz = check_real("dataset.camera_hz", self.camera_hz, 0.0, 60.0,
                                        low_open=True, high_open=True)
        self.gt_hz = check_real("dataset.gt_hz", self.gt_hz, 0.0, 1000.0,
                                low_open=True, high_open=True)
        rate = self.camera_hz if self.camera_hz is not None else PRESETS[self.preset].camera_hz
        if self.gt_hz < 2 * rate:
            raise ValueError(
                f"dataset.gt_hz must be at least twice the image rate ({rate} Hz), "
                f"got {self.gt_hz}")
        check_int("dataset.jpeg_quality", self.jpeg_quality, 1, 100)

    def world_preset(self) -> WorldPreset:
        """The preset with this config's size overrides applied."""
        return PRESETS[self.preset].with_overrides(
            train_images=self.train_images, test_images=self.test_images,
            blocks_x=self.blocks_x, blocks_y=self.blocks_y, camera_hz=self.camera_hz,
        )
