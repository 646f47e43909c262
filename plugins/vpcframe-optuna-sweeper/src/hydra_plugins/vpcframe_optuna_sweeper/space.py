"""Hydra's override syntax as an Optuna search space.

``choice(a, b)`` / ``a,b``: categorical; ``range(10, 200)`` / ``range(1, 10, 3)``: integers (or
floats) from start to stop *exclusive*, as Hydra's range; ``interval(a, b)``: floats in [a, b],
``int(interval(a, b))``: integers in [a, b]; ``tag(log, interval(...))``: log scale. Any other
override is passed to every trial unchanged.
"""


import re
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.core.override_parser.types import ChoiceSweep, IntervalSweep, Override, RangeSweep
from hydra.errors import CompactHydraException

_PLAIN = re.compile(r"^[A-Za-z0-9_./+-]+$")


class SearchSpaceError(CompactHydraException):
    """A search-space override Optuna cannot sample (one line naming the key)."""


@dataclass(frozen=True)
class SearchSpace:
    """``distributions``: key -> Optuna distribution; ``fixed``: overrides every trial gets."""

    distributions: Mapping[str, Any]
    fixed: Sequence[str]


def parse_space(params: Mapping[str, str] | None, arguments: Sequence[str]) -> SearchSpace:
    """The search space of ``hydra.sweeper.params`` merged with the command line's overrides
    (a key given on both: the command line wins). Raises :class:`SearchSpaceError`."""
    parser = OverridesParser.create()
    lines = [f"{key}={value}" for key, value in (params or {}).items()] + list(arguments)
    by_key: dict[str, Override] = {}
    for override in parser.parse_overrides(lines):
        by_key.pop(override.get_key_element(), None)  # keep the command line's order
        by_key[override.get_key_element()] = override
    distributions, fixed = {}, []
    for key, override in by_key.items():
        if override.is_sweep_override():
            distributions[key] = distribution_of(key, override)
        else:
            fixed.append(override.input_line or f"{key}={override.get_value_element_as_str()}")
    if not distributions:
        raise SearchSpaceError("vpcframe: error: hydra/sweeper=vpc_optuna: no search space: give "
                               "one as 'key=interval(a, b)', 'key=range(a, b)' or 'key=choice(...)' "
                               "or in hydra.sweeper.params")
    return SearchSpace(distributions, tuple(fixed))


def distribution_of(key: str, override: Override) -> Any:
    """The Optuna distribution of one sweep override."""
    import optuna.distributions as dist

    value = override.value()
    log = "log" in getattr(value, "tags", set())
    if isinstance(value, ChoiceSweep) and not log:
        choices = [_plain(v) for v in value.list]
        return dist.CategoricalDistribution(choices)
    if isinstance(value, RangeSweep) and not log:
        values = list(value.range())
        if not values:
            raise SearchSpaceError(f"vpcframe: error: {key}: the range is empty ({override.input_line})")
        if all(isinstance(v, int) for v in values):
            return dist.IntDistribution(values[0], values[-1], step=int(value.step))
        return dist.CategoricalDistribution(values)
    if isinstance(value, IntervalSweep):
        low, high = value.start, value.end
        if low is None or high is None or not low < high:
            raise SearchSpaceError(f"vpcframe: error: {key}: expected interval(low, high) with "
                                   f"low < high, got {override.input_line}")
        if log and low <= 0:
            raise SearchSpaceError(f"vpcframe: error: {key}: a log interval needs low > 0, got {low}")
        if isinstance(low, int) and isinstance(high, int):
            return dist.IntDistribution(low, high, log=log)
        return dist.FloatDistribution(float(low), float(high), log=log)
    raise SearchSpaceError(
        f"vpcframe: error: {key}: hydra/sweeper=vpc_optuna samples choice(...), range(...) and "
        f"[int(]interval(...)[)] (tag(log, ...) on intervals only), got {override.input_line}")


def _plain(value: Any) -> Any:
    """A choice element as a plain Python value (a quoted string as its text)."""
    return getattr(value, "text", value)


def as_override(key: str, value: Any) -> str:
    """``key=value`` in Hydra's override syntax (strings quoted when they need it)."""
    if value is None:
        return f"{key}=null"
    if isinstance(value, bool):
        return f"{key}={str(value).lower()}"
    if isinstance(value, (int, float)) or _PLAIN.match(str(value)):
        return f"{key}={value}"
    escaped = str(value).replace("\\", "\\\\").replace("'", "\\'")
    return f"{key}='{escaped}'"
