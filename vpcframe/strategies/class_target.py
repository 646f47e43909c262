"""Run any strategy at a target number of classes (``class_target.*``; the search and its
guarantees: docs/strategies.md "Equal class counts"). :func:`with_class_target` wraps the
constructed strategy (``vpcframe/config/run.py`` ``load_run``); ``partition_training`` logs the
wrapper's :attr:`ClassTargetStrategy.search_stats` as ``partition/class_target_*``."""

from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from vpcframe.plugins.contracts import Strategy
from vpcframe.types import Poses
from vpcframe.validation import check_int, check_real

log = logging.getLogger(__name__)

#: Largest factor between consecutive values before the target is bracketed.
MAX_STEP = 4.0


@dataclass
class ClassTargetConfig:
    """``class_target.*``: ``n_classes`` (>= 1; ``None``: no search), accepted relative
    deviation ``tolerance`` in [0, 1), ``max_partitions`` (>= 1) and the searched ``param``
    (``None``: the config's ``class_count_knob``)."""

    n_classes: Optional[int] = None
    tolerance: float = 0.02
    max_partitions: int = 12
    param: Optional[str] = None

    def __post_init__(self) -> None:
        if self.n_classes is not None:
            check_int("class_target.n_classes", self.n_classes, 1)
        check_real("class_target.tolerance", self.tolerance, 0.0, 1.0, high_open=True)
        check_int("class_target.max_partitions", self.max_partitions, 1)

    def accepts(self, count: int) -> bool:
        """Whether ``count`` classes is within the tolerance of the target."""
        return abs(count - self.n_classes) <= self.tolerance * self.n_classes


@dataclass(frozen=True)
class Knob:
    """The searched parameter; ``sign`` +1: more classes as it grows, -1: fewer."""

    name: str
    integer: bool
    sign: int


def knob_of(config: Any, param: str | None) -> Knob:
    """The :class:`Knob` of a strategy config; ``ValueError`` naming ``class_target.param`` if
    the config has no such numeric field."""
    declared = getattr(type(config), "class_count_knob", None)
    name = param or (declared[0] if declared else None)
    fields = {f.name for f in dataclasses.fields(config)} if dataclasses.is_dataclass(config) else set()
    if name is None or name not in fields:
        raise ValueError(
            f"class_target.param must name a numeric parameter of strategy "
            f"'{getattr(config, 'name', '?')}' ({', '.join(sorted(fields - {'name'})) or 'none'}), "
            f"got {name!r}")
    value = getattr(config, name)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"class_target.param: strategy.{name} is not a number ({value!r})")
    sign = declared[1] if declared and declared[0] == name else 1
    return Knob(name=name, integer=isinstance(value, int), sign=int(sign))


class ClassTargetStrategy(Strategy):
    """``inner`` with its knob searched for ``target.n_classes`` classes at each partition;
    ``config`` and ``needs_features`` are the inner strategy's. After :meth:`partition`,
    :attr:`search_stats` holds ``class_target_value`` and ``class_target_partitions``."""

    def __init__(self, inner: Strategy, target: ClassTargetConfig) -> None:
        super().__init__(inner.config)
        self.inner, self.target = inner, target
        self.knob = knob_of(inner.config, target.param)
        self.needs_features = inner.needs_features
        self.search_stats: dict[str, float] = {}

    def check_inputs(self, n_images: int) -> None:
        self.inner.check_inputs(n_images)
        if self.target.n_classes > n_images:
            raise ValueError(f"class_target.n_classes must be <= the number of training images "
                             f"({n_images}), got {self.target.n_classes}")

    def _with_value(self, value: float) -> Strategy:
        value = int(value) if self.knob.integer else float(value)
        config = dataclasses.replace(self.inner.config, **{self.knob.name: value})
        return type(self.inner)(config)

    def partition(self, poses: Poses, features: np.ndarray | None, seed: int) -> np.ndarray:
        n = len(poses)
        memo: dict[float, tuple[int, np.ndarray]] = {}

        def count(value: float) -> int:
            if value not in memo:
                labels = np.asarray(self._with_value(value).partition(poses, features, seed))
                memo[value] = (len(np.unique(labels)), labels)
                log.info("class_target: strategy.%s=%s -> %d classes", self.knob.name,
                         _fmt(value), memo[value][0])
            return memo[value][0]

        value = search(count, self._start(), self.knob, self.target, n)
        missed = not self.target.accepts(memo[value][0])
        self.search_stats = {"class_target_value": float(value),
                             "class_target_partitions": float(len(memo)),
                             "class_target_missed": float(missed)}
        log.info("class_target: strategy.%s=%s gives %d classes (target %d, %d partitions)",
                 self.knob.name, _fmt(value), memo[value][0], self.target.n_classes, len(memo))
        return memo[value][1]

    def _start(self) -> float:
        """The target itself for ``K`` (it counts classes), else the configured value."""
        if self.knob.name == "K" and self.knob.sign > 0:
            return float(self.target.n_classes)
        return float(getattr(self.inner.config, self.knob.name))


#: A real-valued knob's bracket narrower than this factor has "no value left" in it.
MIN_BRACKET = 1.01


def search(count, start: float, knob: Knob, target: ClassTargetConfig, n_images: int) -> float:
    """The first knob value whose ``count(value)`` the target accepts (an integer knob's
    values are whole floats in ``[1, n_images]``).

    When no value is left between the two closest values that bracket the target (two
    neighbouring integers, or a real-valued bracket narrower than :data:`MIN_BRACKET`: the
    count jumps over the target there), the closer of the two is returned and a warning line
    logged — the knob cannot do better. A one-line ``ValueError`` naming the closest value when
    ``max_partitions`` are spent first, or the strategy refuses a value."""
    goal = target.n_classes
    tried: dict[float, int] = {}
    value = _snap(start, knob, n_images)
    while True:
        try:
            tried[value] = count(value)
        except ValueError as exc:  # the strategy refuses this value: a bound of the search
            raise _failure(knob, target, tried, f"strategy.{knob.name}={_fmt(value)} is refused "
                           f"({exc})") from exc
        if target.accepts(tried[value]):
            return value
        if len(tried) >= target.max_partitions:
            raise _failure(knob, target, tried, f"{len(tried)} partitions computed")
        nxt = _next_value(tried, goal, knob, n_images)
        if nxt is None or nxt in tried:
            bracket = _bracket(tried, goal, knob)
            if bracket is None:
                raise _failure(knob, target, tried, "no value left between the closest two")
            best = _closest({v: tried[v] for v in bracket}, goal)
            log.warning(
                "class_target: n_classes=%d (± %.0f%%) lies between two neighbouring values of "
                "strategy.%s (%s); using the closest, strategy.%s=%s (%d classes)", goal,
                100 * target.tolerance, knob.name,
                ", ".join(f"{_fmt(v)} gives {tried[v]}" for v in bracket),
                knob.name, _fmt(best), tried[best])
            return best
        value = nxt


def _bracket(tried: dict[float, int], goal: int, knob: Knob) -> tuple[float, float] | None:
    """The closest values on either side of the target (by count), ``None`` if one side has
    none."""
    below = [v for v, c in tried.items() if c < goal]
    above = [v for v, c in tried.items() if c > goal]
    if not below or not above:
        return None
    lo = (max if knob.sign > 0 else min)(below)
    hi = (min if knob.sign > 0 else max)(above)
    return lo, hi


def _closest(tried: dict[float, int], goal: int) -> float:
    """The value whose count is nearest the target (ties: the smaller value)."""
    return min(tried, key=lambda v: (abs(tried[v] - goal), v))


def _next_value(tried: dict[float, int], goal: int, knob: Knob, n_images: int) -> float | None:
    """Secant on log-log: inside the bracket if any, else extrapolated (at most MAX_STEP)."""
    bracket = _bracket(tried, goal, knob)
    if bracket is not None:
        lo, hi = bracket
        a, b = sorted((lo, hi))
        if not knob.integer and b <= a * MIN_BRACKET:
            return None
        guess = _secant(lo, tried[lo], hi, tried[hi], goal)
        if guess is None or not a < guess < b:
            guess = math.sqrt(a * b)
        if knob.integer:
            guess = float(min(max(round(guess), a + 1), b - 1))
            return guess if a < guess < b else None
        return guess
    ordered = sorted(tried, key=lambda v: abs(math.log(max(tried[v], 1) / goal)))
    last = ordered[0]
    slope = float(knob.sign)
    if len(ordered) > 1:
        other = ordered[1]
        s = _slope(last, tried[last], other, tried[other])
        if s is not None and s * knob.sign > 0:
            slope = s
    step = (math.log(goal) - math.log(max(tried[last], 1))) / slope
    step = max(-math.log(MAX_STEP), min(math.log(MAX_STEP), step))
    guess = _snap(last * math.exp(step), knob, n_images)
    if guess in tried:  # a plateau (the same count on a stretch): step beyond what was tried
        up = step > 0
        edge = (max if up else min)(tried)
        guess = _snap(edge * (MAX_STEP if up else 1 / MAX_STEP), knob, n_images)
    return guess


def _slope(v1: float, c1: int, v2: float, c2: int) -> float | None:
    if v1 == v2 or c1 == c2 or min(v1, v2, c1, c2) <= 0:
        return None
    return (math.log(c2) - math.log(c1)) / (math.log(v2) - math.log(v1))


def _secant(v1: float, c1: int, v2: float, c2: int, goal: int) -> float | None:
    s = _slope(v1, c1, v2, c2)
    if s is None:
        return None
    return v1 * math.exp((math.log(goal) - math.log(c1)) / s)


def _snap(value: float, knob: Knob, n_images: int) -> float:
    if knob.integer:
        return float(min(max(round(value), 1), n_images))
    return float(value)


def _fmt(value: float) -> str:
    return str(int(value)) if float(value).is_integer() else f"{value:.4g}"


def _failure(knob: Knob, target: ClassTargetConfig, tried: dict[float, int],
             why: str) -> ValueError:
    goal = target.n_classes
    if not tried:
        return ValueError(f"class_target.n_classes={goal} not reached by strategy.{knob.name}: {why}")
    best = _closest(tried, goal)
    return ValueError(
        f"class_target.n_classes={goal} (± {target.tolerance:.0%}) not reached by "
        f"strategy.{knob.name}: {why}; closest strategy.{knob.name}={_fmt(best)} gives "
        f"{tried[best]} classes")


def with_class_target(strategy: Strategy, target: ClassTargetConfig) -> Strategy:
    """``strategy`` itself when ``target.n_classes`` is ``None``, else a
    :class:`ClassTargetStrategy` around it."""
    return strategy if target.n_classes is None else ClassTargetStrategy(strategy, target)


__all__ = ["ClassTargetConfig", "ClassTargetStrategy", "Knob", "knob_of", "search",
           "with_class_target"]
