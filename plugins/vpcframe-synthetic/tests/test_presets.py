"""The ``revisits`` preset has the properties it is built for (docs/data_synthetic.md), measured
from the planned sessions' poses against the ``default`` world; existing worlds keep their key."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest
from scipy.spatial import cKDTree
from vpcframe_synthetic.config import SyntheticConfig
from vpcframe_synthetic.generate import GenerationParams
from vpcframe_synthetic.presets import PRESETS
from vpcframe_synthetic.sessions import SessionSpec, plan_sessions
from vpcframe_synthetic.weather import WEATHERS
from vpcframe_synthetic.world import generate_world


@lru_cache(maxsize=2)
def _train(preset: str):
    """The planned training session of ``preset`` (seed 0, the preset's own weathers)."""
    p = PRESETS[preset]
    specs = [SessionSpec("2012-03-31", p.train_weather, "train", p.train_images),
             SessionSpec("2012-08-04", p.test_weather, "test", p.test_images)]
    return plan_sessions(generate_world(p, 0), specs, p.camera_hz, 100.0, 0)[0]


def stretch_speed_ratio(xy: np.ndarray, t_s: np.ndarray, stretch_m: float = 20.0) -> float:
    """90th / 10th percentile of the mean moving speed over consecutive ``stretch_m`` stretches
    of travel (steps slower than 0.2 m/s, i.e. stops, left out)."""
    step = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    dt = np.diff(t_s)
    moving = step / dt > 0.2
    stretch = (np.concatenate([[0.0], np.cumsum(step)])[1:] // stretch_m).astype(int)
    speeds = [step[m].sum() / dt[m].sum() for b in np.unique(stretch)
              if (m := (stretch == b) & moving).sum() > 5]
    return float(np.percentile(speeds, 90) / np.percentile(speeds, 10))


def opposite_revisit_share(xy: np.ndarray, yaw: np.ndarray, t_s: np.ndarray) -> float:
    """Share of the images with another image within 3 m, heading opposite (> 150° apart) and
    more than 60 s later or earlier: the same street driven the other way on a revisit."""
    pairs = cKDTree(xy).query_pairs(3.0, output_type="ndarray")
    turn = np.abs((yaw[pairs[:, 0]] - yaw[pairs[:, 1]] + np.pi) % (2 * np.pi) - np.pi)
    gap = np.abs(t_s[pairs[:, 0]] - t_s[pairs[:, 1]])
    hits = pairs[(turn > np.radians(150)) & (gap > 60)]
    return len(np.unique(hits)) / len(xy)


def _measure(preset: str) -> tuple[float, float]:
    plan = _train(preset)
    t_s = plan.image_utime / 1e6
    return (stretch_speed_ratio(plan.image_xy, t_s),
            opposite_revisit_share(plan.image_xy, plan.image_yaw, t_s))


def test_revisits_speed_varies_at_least_threefold_along_the_route():
    ratio, _ = _measure("revisits")
    default_ratio, _ = _measure("default")
    assert ratio >= 3.0, ratio
    assert default_ratio < 2.0, default_ratio  # the default world is the steady one


def test_revisits_drives_streets_in_both_directions_more_than_default():
    _, share = _measure("revisits")
    _, default_share = _measure("default")
    assert share >= 0.4, share
    assert share > default_share + 0.1, (share, default_share)


def test_revisits_sessions_are_in_different_seasons_and_the_config_follows_the_preset():
    p = PRESETS["revisits"]
    train, test = WEATHERS[p.train_weather], WEATHERS[p.test_weather]
    assert p.train_weather != p.test_weather
    assert train.foliage == 0.0 and test.foliage > 0.5  # winter branches vs summer leaves
    assert train.grass_colour != test.grass_colour  # snow-covered ground vs grass
    cfg = SyntheticConfig(preset="revisits")
    assert (cfg.train_weather, cfg.test_weather) == (p.train_weather, p.test_weather)
    assert SyntheticConfig(preset="revisits", train_weather="dusk_foliage").train_weather == \
        "dusk_foliage"
    assert SyntheticConfig().train_weather == "cloudy_bare"


@pytest.mark.parametrize("preset", ["tiny", "default", "nclt_scale"])
def test_existing_worlds_keep_their_cache_key(preset):
    # The driving/season fields are left out of the key at their defaults, so worlds generated
    # before they existed are reused; a preset that sets them gets its own key.
    inputs = GenerationParams.from_config(SyntheticConfig(preset=preset)).key_inputs()
    assert "speed_variation" not in inputs["preset"]
    revisits = GenerationParams.from_config(SyntheticConfig(preset="revisits")).key_inputs()
    assert revisits["preset"]["speed_variation"] == PRESETS["revisits"].speed_variation
