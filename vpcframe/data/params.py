"""Validators shared by the dataset configs and loader functions.

Each raises :class:`ValueError` naming the parameter (``dataset.camera``) and what was expected.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from typing import Any

BAD_IMAGE_POLICIES = ("skip", "error")


def check_int(name: str, value: Any, low: int | None = None, high: int | None = None) -> int:
    """``value`` as an int in ``[low, high]`` (bounds optional); bools are refused."""
    ok = isinstance(value, numbers.Integral) and not isinstance(value, bool)
    if ok and low is not None and value < low:
        ok = False
    if ok and high is not None and value > high:
        ok = False
    if not ok:
        if low is not None and high is not None:
            want = f"an integer in {low}..{high}"
        elif low is not None:
            want = f"an integer >= {low}"
        else:
            want = "an integer"
        raise ValueError(f"{name} must be {want}, got {value!r}")
    return int(value)


def check_nonnegative_float(name: str, value: Any) -> float:
    """``value`` as a finite float ``>= 0``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) \
            or not math.isfinite(value) or value < 0:
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return float(value)


def check_choice(name: str, value: Any, choices: Sequence[str]) -> str:
    """``value`` if it is one of ``choices``."""
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, choices))}, got {value!r}")
    return str(value)


def check_name(name: str, value: Any) -> str:
    """A non-empty string usable as one path component (no separator, not ``.``/``..``)."""
    if not isinstance(value, str) or not value or value in (".", "..") or "/" in value \
            or "\\" in value:
        raise ValueError(f"{name} must be a non-empty folder/file name without '/', got {value!r}")
    return value


def check_optional_folder(name: str, value: Any) -> str | None:
    """``None`` (not set yet: checked when the dataset is built) or a non-empty path string."""
    if value is not None and (not isinstance(value, str) or not value):
        raise ValueError(f"{name} must be a folder path, got {value!r}")
    return value
