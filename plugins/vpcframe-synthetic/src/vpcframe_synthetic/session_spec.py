"""What one session of the synthetic campus is asked to be (:class:`SessionSpec`), and its
clock: apart from :mod:`vpcframe_synthetic.sessions` (which plans the drive and needs scipy),
so that a cached world is found from its parameters without importing the generator."""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime, timedelta, timezone

from vpcframe_synthetic.weather import WEATHERS

ROLES = ("train", "test")
#: Local time of day the sessions start (UTC hours), so utimes look like NCLT's.
START_HOUR_UTC = 15


@dataclass(frozen=True)
class SessionSpec:
    """One session to generate: ``date`` (``YYYY-MM-DD``, the folder name), ``weather`` (a
    key of :data:`~vpcframe_synthetic.weather.WEATHERS`), ``role`` (``train`` or
    ``test``; test routes are drawn against the train route) and ``n_images``."""

    date: str
    weather: str
    role: str
    n_images: int

    def __post_init__(self) -> None:
        if self.role not in ROLES:
            raise ValueError(f"session role must be one of {ROLES}, got {self.role!r}")
        if self.weather not in WEATHERS:
            raise ValueError(f"session weather must be one of {sorted(WEATHERS)}, "
                             f"got {self.weather!r}")
        if not isinstance(self.n_images, int) or self.n_images < 2:
            raise ValueError(f"a session needs n_images >= 2, got {self.n_images!r}")
        start_utime(self.date)  # a YYYY-MM-DD date


def start_utime(date: str) -> int:
    """Microseconds since the epoch at ``START_HOUR_UTC`` on ``date`` (``YYYY-MM-DD``)."""
    day = datetime.strptime(date, "%Y-%m-%d").replace(tzinfo=timezone.utc)
    return int((day + timedelta(hours=START_HOUR_UTC)).timestamp()) * 1_000_000
