"""``SyntheticConfig`` validates every parameter up front, naming it."""

from __future__ import annotations

import pytest
from vpcframe_synthetic.config import SyntheticConfig


def test_defaults_are_valid():
    cfg = SyntheticConfig()
    assert cfg.preset == "default" and cfg.train_date == "2012-03-31"
    p = cfg.world_preset()
    assert (p.train_images, p.test_images) == (2400, 2000)


def test_overrides_replace_preset_sizes():
    p = SyntheticConfig(preset="tiny", train_images=50, blocks_y=3, camera_hz=4.0).world_preset()
    assert (p.train_images, p.test_images, p.blocks_y, p.camera_hz) == (50, 250, 3, 4.0)


def test_unknown_preset_lists_the_valid_ones():
    with pytest.raises(ValueError) as err:
        SyntheticConfig(preset="huge")
    msg = str(err.value)
    assert "dataset.preset" in msg and "'huge'" in msg
    for name in ("tiny", "default", "nclt_scale"):
        assert name in msg


@pytest.mark.parametrize("field, value, expect", [
    ("world_seed", -1, "dataset.world_seed"),
    ("world_seed", True, "dataset.world_seed"),
    ("render_width", 8, "dataset.render_width"),
    ("render_height", 4096, "dataset.render_height"),
    ("render_width", 64.5, "dataset.render_width"),
    ("hfov_deg", 0.0, "dataset.hfov_deg"),
    ("hfov_deg", 200.0, "dataset.hfov_deg"),
    ("train_date", "31/03/2012", "dataset.train_date"),
    ("test_date", "2012-13-01", "dataset.test_date"),
    ("train_weather", "rainy", "dataset.train_weather"),
    ("test_weather", "", "dataset.test_weather"),
    ("train_images", 0, "dataset.train_images"),
    ("test_images", -5, "dataset.test_images"),
    ("blocks_x", 0, "dataset.blocks_x"),
    ("blocks_y", 100, "dataset.blocks_y"),
    ("camera_hz", 0.0, "dataset.camera_hz"),
    ("gt_hz", -1.0, "dataset.gt_hz"),
    ("jpeg_quality", 0, "dataset.jpeg_quality"),
    ("jpeg_quality", 101, "dataset.jpeg_quality"),
])
def test_bad_values_name_the_parameter(field, value, expect):
    with pytest.raises(ValueError, match=expect):
        SyntheticConfig(**{field: value})


def test_weather_error_lists_the_weathers():
    with pytest.raises(ValueError, match="cloudy_bare.*sunny_foliage"):
        SyntheticConfig(train_weather="rainy")


def test_same_dates_are_refused():
    with pytest.raises(ValueError, match="dataset.train_date and dataset.test_date"):
        SyntheticConfig(train_date="2012-08-04", test_date="2012-08-04")


def test_ground_truth_must_be_faster_than_the_camera():
    with pytest.raises(ValueError, match="dataset.gt_hz"):
        SyntheticConfig(gt_hz=8.0)  # default preset: 5 Hz images
    SyntheticConfig(preset="tiny", gt_hz=8.0)  # tiny: 1.5 Hz, fine
