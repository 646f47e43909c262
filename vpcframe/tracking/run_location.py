"""Where a run with given overrides writes (``tracking.uri``, ``tracking.experiment``,
``paths.outputs``), resolved by composing vpcframe's config as a run does; for
``vpcframe-report paths.outputs=DIR``."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

#: The overrides that can move a run's store (anything else is refused, to keep this cheap).
LOCATION_KEYS = ("paths.outputs", "tracking.uri", "tracking.experiment")


@dataclass(frozen=True)
class RunLocation:
    """``tracking_uri`` and ``experiment`` as a run logs to them; ``outputs`` its folder."""

    tracking_uri: str
    experiment: str
    outputs: Path


def run_location(overrides: Sequence[str] = ()) -> RunLocation:
    """Where a run with ``overrides`` (of :data:`LOCATION_KEYS` only, else ``ValueError``) writes."""
    from hydra import compose, initialize_config_module

    from vpcframe.config.store import register_configs

    for override in overrides:
        key, eq, _ = override.partition("=")
        if not eq or key.lstrip("+") not in LOCATION_KEYS:
            raise ValueError(f"{override!r}: expected KEY=VALUE with KEY one of "
                             f"{', '.join(LOCATION_KEYS)} (the keys that place a run's store)")
    register_configs()
    try:
        with initialize_config_module(version_base="1.3", config_module="vpcframe.conf"):
            cfg = compose(config_name="config", overrides=list(overrides))
            return RunLocation(str(cfg.tracking.uri), str(cfg.tracking.experiment),
                               Path(str(cfg.paths.outputs)).expanduser().resolve())
    except Exception as exc:  # Hydra's composition errors, in one line
        raise ValueError(f"{' '.join(overrides)}: {str(exc).splitlines()[0]}") from None
