"""The synthetic campus: vpcframe's default dataset (``dataset=synthetic``), a plugin
distribution of its own (``vpcframe-synthetic``) that uses only the public API, :mod:`vpcframe.api`.

A seeded procedural campus (:mod:`.world`: paths, buildings with distinct facades, trees, lamp
posts) is driven by a robot in several sessions (:mod:`.sessions`: routes, speed profile with
stops, NCLT-like clocks), each under its own weather (:mod:`.weather`), rendered by a
vectorized 2.5-D ray caster (:mod:`.render`) and written in the NCLT on-disk layout
(:mod:`.generate`), so that the real NCLT loader reads it (:mod:`.plugin`).
"""

from vpcframe_synthetic.config import SyntheticConfig
from vpcframe_synthetic.presets import PRESETS, WorldPreset
from vpcframe_synthetic.weather import WEATHERS, Weather

__all__ = ["PRESETS", "WEATHERS", "SyntheticConfig", "Weather", "WorldPreset"]
