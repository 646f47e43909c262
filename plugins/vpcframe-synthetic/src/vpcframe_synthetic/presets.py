"""Size presets of the synthetic campus (``dataset.preset``).

A preset fixes how big the campus is (a grid of blocks between paths), how many images each
session records, and how the robot drives it: how much its cruise speed varies, how often the
training route comes back along a street it drove the other way, and the two sessions' default
weather (season). What each preset stresses: docs/data_synthetic.md.
"""

from __future__ import annotations

from dataclasses import dataclass, replace


@dataclass(frozen=True)
class WorldPreset:
    """Sizes of one synthetic world.

    Attributes:
        name: the preset's name (``tiny``, ``default``, ``nclt_scale``).
        blocks_x: campus blocks along x (north); the path grid has ``blocks_x + 1`` rows.
        blocks_y: campus blocks along y (east).
        block_size_m: mean spacing of the path grid in metres (each spacing varies ±20 %).
        train_images: images of the training session.
        test_images: images of the test session.
        camera_hz: image rate in Hz of simulated time (NCLT: about 5).
        description: one line for docs and logs.
        speed_variation: relative amplitude of the slow cruise-speed variation of both
            sessions (0.25: ~1.5x between slow and fast stretches; 0.6: >= 3x).
        opposite_revisits: weight factor the training route gives a street it has driven only
            in the other direction (1: no preference; larger: more both-direction revisits).
        train_weather, test_weather: default weather of the two sessions (a key of
            ``weather.WEATHERS``; ``dataset.train_weather`` / ``test_weather`` override).
    """

    name: str
    blocks_x: int
    blocks_y: int
    block_size_m: float
    train_images: int
    test_images: int
    camera_hz: float
    description: str
    speed_variation: float = 0.25
    opposite_revisits: float = 1.0
    train_weather: str = "cloudy_bare"
    test_weather: str = "sunny_foliage"

    def with_overrides(self, **sizes: float | None) -> "WorldPreset":
        """This preset with the given non-``None`` fields replaced."""
        return replace(self, **{k: v for k, v in sizes.items() if v is not None})


#: Fields of :class:`WorldPreset` about driving and season, left out of a world's cache key while
#: they have their default value (so adding them did not change the key of existing worlds).
TUNING_FIELDS = ("speed_variation", "opposite_revisits", "train_weather", "test_weather")

PRESETS: dict[str, WorldPreset] = {
    p.name: p
    for p in (
        WorldPreset(
            "tiny", blocks_x=2, blocks_y=1, block_size_m=30.0, train_images=300,
            test_images=250, camera_hz=1.5,
            description="2 blocks, ~300/250 images at 1.5 Hz: for tests (generates in seconds)",
        ),
        WorldPreset(
            "default", blocks_x=3, blocks_y=2, block_size_m=46.0, train_images=2400,
            test_images=2000, camera_hz=5.0,
            description="6 blocks, ~2400/2000 images at 5 Hz (~0.6 km): the default experiment",
        ),
        WorldPreset(
            "revisits", blocks_x=3, blocks_y=2, block_size_m=46.0, train_images=2400,
            test_images=2000, camera_hz=5.0, speed_variation=0.9, opposite_revisits=12.0,
            train_weather="snow_bare", test_weather="sunny_foliage",
            description="the default campus driven at speeds varying >= 3x, streets revisited "
                        "in both directions, winter (snow) vs summer: the paper's reasons",
        ),
        WorldPreset(
            "nclt_scale", blocks_x=6, blocks_y=9, block_size_m=60.0, train_images=25000,
            test_images=24000, camera_hz=5.0,
            description="54 blocks, ~25k images per session at 5 Hz (5-6 km), like NCLT",
        ),
    )
}
