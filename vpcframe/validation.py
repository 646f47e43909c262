"""Parameter checks shared by every config section and plugin.

Each check takes the dotted key users type on the command line (``strategy.K``,
``dataset.camera``, ``extractor.image_size``), the value, and what is allowed; it returns the
value in its canonical Python type or raises :class:`ValueError` whose message starts with
the key and says what was expected, e.g. ``"strategy.K must be an integer >= 1, got 0"``.
Booleans are never accepted as numbers (``true`` is not ``K=1``).

Third-party plugins are welcome to use them: their messages then read like the built-ins'.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable
from typing import Any


def is_int(value: Any) -> bool:
    """Whether ``value`` is an integer (numpy integers included), not a bool."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def is_real(value: Any) -> bool:
    """Whether ``value`` is a real number (ints and numpy floats included), not a bool."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _bounds(low: float | None, high: float | None, low_open: bool, high_open: bool) -> str:
    """``" >= 1"``, ``" in [0, 1)"``, ...: the allowed range in words ('' when unbounded)."""
    if low is not None and high is not None:
        return f" in {'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"
    if low is not None:
        return f" {'>' if low_open else '>='} {low:g}"
    if high is not None:
        return f" {'<' if high_open else '<='} {high:g}"
    return ""


def _within(value: float, low: float | None, high: float | None, low_open: bool,
            high_open: bool) -> bool:
    if low is not None and (value <= low if low_open else value < low):
        return False
    if high is not None and (value >= high if high_open else value > high):
        return False
    return True


def check_int(key: str, value: Any, low: int | None = None, high: int | None = None) -> int:
    """``value`` as an ``int`` in ``[low, high]`` (``None``: that side unbounded)."""
    if not is_int(value) or not _within(value, low, high, False, False):
        raise ValueError(f"{key} must be an integer{_bounds(low, high, False, False)}, "
                         f"got {value!r}")
    return int(value)


def check_optional_int(key: str, value: Any, low: int | None = None,
                       high: int | None = None) -> int | None:
    """Like :func:`check_int`, but ``None`` (``null``: "off") is allowed and returned."""
    if value is None:
        return None
    if not is_int(value) or not _within(value, low, high, False, False):
        raise ValueError(f"{key} must be null or an integer{_bounds(low, high, False, False)}, "
                         f"got {value!r}")
    return int(value)


def check_real(key: str, value: Any, low: float | None = None, high: float | None = None, *,
               low_open: bool = False, high_open: bool = False) -> float:
    """``value`` as a finite ``float`` in the interval from ``low`` to ``high``.

    The interval is closed unless ``low_open`` / ``high_open``; ``None`` leaves a side
    unbounded (NaN and infinities are always refused).
    """
    if not is_real(value) or not math.isfinite(value) \
            or not _within(value, low, high, low_open, high_open):
        raise ValueError(f"{key} must be a finite number{_bounds(low, high, low_open, high_open)}, "
                         f"got {value!r}")
    return float(value)


#: The largest seed numpy's legacy generator (and so ``pl.seed_everything``) accepts.
MAX_SEED = 2**32 - 1


def check_seed(key: str, value: Any) -> int:
    """``value`` as a random seed: an integer in ``[0, 2**32 - 1]`` (numpy's range)."""
    if not is_int(value) or not 0 <= value <= MAX_SEED:
        raise ValueError(f"{key} must be an integer in [0, 2**32 - 1 = {MAX_SEED}], got {value!r}")
    return int(value)


def check_bool(key: str, value: Any) -> bool:
    """``value`` if it is a bool (``true``/``false`` in YAML; 0/1 are refused)."""
    if not isinstance(value, bool):
        raise ValueError(f"{key} must be true or false, got {value!r}")
    return value


def check_choice(key: str, value: Any, choices: Iterable[str]) -> str:
    """``value`` if it is one of ``choices`` (listed in the message, in the given order)."""
    options = list(choices)
    if not isinstance(value, str) or value not in options:
        raise ValueError(f"{key} must be one of {', '.join(map(repr, options))}, got {value!r}")
    return value


def check_val_fraction(value: Any) -> float:
    """``data.val_fraction`` as a float in [0, 1) (the share of training images held out)."""
    return check_real("data.val_fraction", value, 0.0, 1.0, high_open=True)
