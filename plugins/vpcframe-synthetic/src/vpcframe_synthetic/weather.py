"""Weather and season of a session: everything that changes between two drives of the campus.

Weather changes the light, the sky, the ground and foliage colours and the camera, never the
geometry: the same place stays recognisable under another weather.
"""

from __future__ import annotations

from dataclasses import dataclass

RGB = tuple[float, float, float]


@dataclass(frozen=True)
class Weather:
    """Appearance parameters of one session. Colours are RGB in [0, 1].

    Attributes:
        name: the preset name (``cloudy_bare``, ``sunny_foliage``, ...).
        sky_zenith, sky_horizon: sky colour straight up and at the horizon.
        cloud_cover: share of the sky covered by clouds, 0..1 (1 = overcast).
        cloud_colour: colour of the clouds.
        sun_azimuth_deg: compass direction of the sun (0 = north, 90 = east).
        sun_elevation_deg: height of the sun above the horizon, degrees (> 0).
        sun_strength: directional light added on surfaces facing the sun, 0..1.
        ambient: light every surface gets, 0..1.
        shadows: whether buildings and trees cast shadows on the ground.
        foliage: 0 (bare branches) .. 1 (full leaves) of deciduous trees.
        leaf_colour: colour of leaves (deciduous trees in leaf).
        branch_colour: colour of bare branches and trunks.
        conifer_colour: colour of the evergreen trees.
        grass_colour, path_colour, asphalt_colour, paving_colour: ground materials.
        window_reflection: colour that glass reflects (a tint of the sky).
        fog_colour: colour far objects fade to; ``fog_distance_m`` the 1/e distance.
        tint: per-channel gain of the camera (white balance).
        saturation: 1 keeps colours, < 1 greys them, > 1 boosts them.
        gamma: exponent applied to the [0, 1] image (< 1 brightens mid-tones).
        noise_sigma: std of the per-pixel Gaussian sensor noise, in 8-bit levels.
        exposure_jitter: std of a per-frame global gain around 1 (auto-exposure wobble).
    """

    name: str
    sky_zenith: RGB
    sky_horizon: RGB
    cloud_cover: float
    cloud_colour: RGB
    sun_azimuth_deg: float
    sun_elevation_deg: float
    sun_strength: float
    ambient: float
    shadows: bool
    foliage: float
    leaf_colour: RGB
    branch_colour: RGB
    conifer_colour: RGB
    grass_colour: RGB
    path_colour: RGB
    asphalt_colour: RGB
    paving_colour: RGB
    window_reflection: RGB
    fog_colour: RGB
    fog_distance_m: float
    tint: RGB
    saturation: float
    gamma: float
    noise_sigma: float
    exposure_jitter: float


WEATHERS: dict[str, Weather] = {
    w.name: w
    for w in (
        Weather(
            name="cloudy_bare",  # NCLT 2012-03-31: overcast, early spring, no leaves
            sky_zenith=(0.70, 0.72, 0.75), sky_horizon=(0.84, 0.85, 0.86), cloud_cover=1.0,
            cloud_colour=(0.74, 0.75, 0.77), sun_azimuth_deg=200.0, sun_elevation_deg=35.0,
            sun_strength=0.12, ambient=0.80, shadows=False, foliage=0.0,
            leaf_colour=(0.42, 0.40, 0.28), branch_colour=(0.40, 0.36, 0.33),
            conifer_colour=(0.16, 0.26, 0.18), grass_colour=(0.44, 0.46, 0.31),
            path_colour=(0.60, 0.59, 0.57), asphalt_colour=(0.33, 0.33, 0.34),
            paving_colour=(0.56, 0.52, 0.48), window_reflection=(0.55, 0.57, 0.60),
            fog_colour=(0.80, 0.81, 0.82), fog_distance_m=260.0, tint=(0.97, 1.0, 1.04),
            saturation=0.8, gamma=1.05, noise_sigma=5.0, exposure_jitter=0.03,
        ),
        Weather(
            name="sunny_foliage",  # NCLT 2012-08-04: sunny summer afternoon, trees in leaf
            sky_zenith=(0.34, 0.50, 0.80), sky_horizon=(0.72, 0.80, 0.90), cloud_cover=0.3,
            cloud_colour=(0.97, 0.97, 0.97), sun_azimuth_deg=235.0, sun_elevation_deg=52.0,
            sun_strength=0.5, ambient=0.6, shadows=True, foliage=1.0,
            leaf_colour=(0.20, 0.44, 0.14), branch_colour=(0.30, 0.24, 0.18),
            conifer_colour=(0.12, 0.30, 0.14), grass_colour=(0.33, 0.52, 0.22),
            path_colour=(0.72, 0.70, 0.66), asphalt_colour=(0.30, 0.30, 0.32),
            paving_colour=(0.70, 0.62, 0.54), window_reflection=(0.45, 0.62, 0.88),
            fog_colour=(0.70, 0.80, 0.92), fog_distance_m=700.0, tint=(1.05, 1.0, 0.92),
            saturation=1.1, gamma=0.95, noise_sigma=2.5, exposure_jitter=0.04,
        ),
        Weather(
            name="snow_bare",  # a winter session (NCLT has several): snow, bare trees
            sky_zenith=(0.74, 0.76, 0.80), sky_horizon=(0.88, 0.89, 0.91), cloud_cover=1.0,
            cloud_colour=(0.84, 0.85, 0.87), sun_azimuth_deg=180.0, sun_elevation_deg=20.0,
            sun_strength=0.08, ambient=0.85, shadows=False, foliage=0.0,
            leaf_colour=(0.40, 0.38, 0.30), branch_colour=(0.28, 0.25, 0.23),
            conifer_colour=(0.20, 0.28, 0.22), grass_colour=(0.90, 0.91, 0.94),
            path_colour=(0.70, 0.70, 0.72), asphalt_colour=(0.42, 0.42, 0.44),
            paving_colour=(0.80, 0.80, 0.82), window_reflection=(0.65, 0.67, 0.70),
            fog_colour=(0.87, 0.88, 0.90), fog_distance_m=180.0, tint=(0.95, 1.0, 1.06),
            saturation=0.6, gamma=1.0, noise_sigma=4.0, exposure_jitter=0.03,
        ),
        Weather(
            name="dusk_foliage",  # an autumn evening: low warm sun, long shadows, dim
            sky_zenith=(0.28, 0.30, 0.52), sky_horizon=(0.92, 0.62, 0.40), cloud_cover=0.4,
            cloud_colour=(0.85, 0.55, 0.45), sun_azimuth_deg=260.0, sun_elevation_deg=12.0,
            sun_strength=0.55, ambient=0.35, shadows=True, foliage=0.8,
            leaf_colour=(0.55, 0.35, 0.12), branch_colour=(0.28, 0.22, 0.18),
            conifer_colour=(0.10, 0.22, 0.12), grass_colour=(0.35, 0.42, 0.20),
            path_colour=(0.62, 0.58, 0.54), asphalt_colour=(0.28, 0.27, 0.28),
            paving_colour=(0.60, 0.50, 0.42), window_reflection=(0.90, 0.60, 0.40),
            fog_colour=(0.75, 0.55, 0.45), fog_distance_m=350.0, tint=(1.10, 0.95, 0.82),
            saturation=1.0, gamma=1.1, noise_sigma=7.0, exposure_jitter=0.05,
        ),
    )
}
