"""Size presets of the synthetic campus (``dataset.preset``).

A preset fixes how big the campus is (a grid of blocks between paths) and how many images each
session records. Everything else (the look, the weather, the camera) is shared by all presets.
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
    """

    name: str
    blocks_x: int
    blocks_y: int
    block_size_m: float
    train_images: int
    test_images: int
    camera_hz: float
    description: str

    def with_overrides(self, **sizes: float | None) -> "WorldPreset":
        """This preset with the given non-``None`` fields replaced."""
        return replace(self, **{k: v for k, v in sizes.items() if v is not None})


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
            "nclt_scale", blocks_x=6, blocks_y=9, block_size_m=60.0, train_images=25000,
            test_images=24000, camera_hz=5.0,
            description="54 blocks, ~25k images per session at 5 Hz (5-6 km), like NCLT",
        ),
    )
}
