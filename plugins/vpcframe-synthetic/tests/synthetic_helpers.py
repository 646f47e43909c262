"""Helpers shared by the synthetic-campus tests."""

from __future__ import annotations

import dataclasses
from functools import lru_cache

import numpy as np
from vpcframe_synthetic.presets import PRESETS
from vpcframe_synthetic.sessions import SessionPlan, SessionSpec, plan_sessions
from vpcframe_synthetic.world import World, generate_world


@lru_cache(maxsize=4)
def world(preset: str = "tiny", seed: int = 0) -> World:
    """The generated world (cached across tests of the process)."""
    return generate_world(PRESETS[preset], seed)


@lru_cache(maxsize=4)
def plans(preset: str = "tiny", seed: int = 0) -> tuple[SessionPlan, SessionPlan]:
    """The planned train and test sessions of the default two-session setup."""
    p = PRESETS[preset]
    specs = [SessionSpec("2012-03-31", "cloudy_bare", "train", p.train_images),
             SessionSpec("2012-08-04", "sunny_foliage", "test", p.test_images)]
    train, test = plan_sessions(world(preset, seed), specs, p.camera_hz, 100.0, seed)
    return train, test


def _subset(obj, idx: np.ndarray):
    """A structure-of-arrays dataclass restricted to rows ``idx``."""
    values = {}
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        values[f.name] = v[idx] if isinstance(v, np.ndarray) else tuple(v[i] for i in idx)
    return dataclasses.replace(obj, **values)


def only_buildings(w: World, keep: list[int]) -> World:
    """``w`` with only the buildings ``keep`` and no trees or lamp posts."""
    keep_arr = np.array(keep, dtype=np.int64)
    none = np.zeros(0, dtype=np.int64)
    return dataclasses.replace(
        w, buildings=_subset(w.buildings, keep_arr), facades=_subset(w.facades, keep_arr),
        trees=_subset(w.trees, none), poles=_subset(w.poles, none),
    )
