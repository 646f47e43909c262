"""The synthetic campus: vpcframe's built-in default dataset (``dataset=synthetic``).

A seeded procedural campus (:mod:`.world`: paths, buildings with distinct facades, trees, lamp
posts) is driven by a robot in several sessions (:mod:`.sessions`: routes, speed profile with
stops, NCLT-like clocks), each under its own weather (:mod:`.weather`), rendered by a
vectorized 2.5-D ray caster (:mod:`.render`) and written in the NCLT on-disk layout
(:mod:`.generate`), so that the real NCLT loader reads it (:mod:`.plugin`).
"""

from vpcframe.data.synthetic.config import SyntheticConfig
from vpcframe.data.synthetic.presets import PRESETS, WorldPreset
from vpcframe.data.synthetic.weather import WEATHERS, Weather

__all__ = ["PRESETS", "WEATHERS", "SyntheticConfig", "Weather", "WorldPreset"]
