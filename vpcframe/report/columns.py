"""What the report shows: the runs' identity columns and metric columns, where each comes from
in MLflow, and how each value is written (the paper's Table 1 style: ``31.6%``)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

from vpcframe.tracking import names


def percent(digits: int) -> Callable[[float], str]:
    """A formatter of shares in [0, 1] as percentages: ``percent(1)(0.316) == "31.6%"``."""
    return lambda value: f"{100.0 * value:.{digits}f}%"


def fixed(digits: int, unit: str = "") -> Callable[[float], str]:
    """A formatter with ``digits`` decimals and an optional unit: ``fixed(1, " m")(3.14)``."""
    return lambda value: f"{value:.{digits}f}{unit}"


def count(value: float) -> str:
    """A count, or a mean of counts: ``728``, ``9.5``."""
    return f"{value:.0f}" if float(value).is_integer() else f"{value:.1f}"


@dataclass(frozen=True)
class Identity:
    """A column that identifies a run, read from an MLflow param."""

    key: str
    header: str
    param: str
    numeric: bool = False


@dataclass(frozen=True)
class MetricColumn:
    """A metric column: ``key`` in the tables, ``header`` its short table header, ``metric``
    the MLflow key, ``fmt`` the writer of one value, ``label`` the axis label of its plots."""

    key: str
    header: str
    metric: str
    fmt: Callable[[float], str]
    label: str
    #: Values are shares in [0, 1] (plotted as percentages).
    share: bool = False
    #: ``"higher"`` / ``"lower"`` is better (the report marks the best value), ``""``: neither.
    better: str = ""


_ID = names.IDENTITY_COLUMNS  # the params are public names (#20)
IDENTITIES: tuple[Identity, ...] = (
    Identity("strategy", "Strategy", _ID["strategy"]),
    Identity("K", "K", _ID["K"], numeric=True),
    Identity("seed", "seed", _ID["seed"], numeric=True),
    Identity("extractor", "extractor", _ID["extractor"]),
    Identity("dataset", "dataset", _ID["dataset"]),
)

P, T = names.PARTITION_PREFIX, names.TEST_PREFIX
#: The paper's Table 1 (#Class, top-5 SR, top-1 NSR, Loss), then the extra columns.
METRICS: tuple[MetricColumn, ...] = (
    MetricColumn("n_classes", "#Class", f"{P}n_classes", count, "number of classes"),
    MetricColumn("sr_top5", "top-5 SR", f"{T}sr_top5", percent(1), "top-5 success rate [%]",
                 share=True, better="higher"),
    MetricColumn("nsr_top1", "top-1 NSR", f"{T}nsr_top1", percent(3),
                 "top-1 normalized success rate [%]", share=True, better="higher"),
    MetricColumn("loss", "Loss", f"{T}loss", fixed(2), "test cross-entropy [nats]",
                 better="lower"),
    MetricColumn("sr_top1", "top-1 SR", f"{T}sr_top1", percent(1), "top-1 success rate [%]",
                 share=True, better="higher"),
    MetricColumn("loc_median_m", "loc. median", f"{T}loc_median_m", fixed(1, " m"),
                 "median localization error [m]", better="lower"),
    MetricColumn("loc_within_18m", "loc. ≤ 18 m", f"{T}loc_within_18m", percent(1),
                 "localized within 18 m [%]", share=True, better="higher"),
)

METRIC_BY_KEY = {column.key: column for column in METRICS}
IDENTITY_BY_KEY = {identity.key: identity for identity in IDENTITIES}

#: Short keys a table may be grouped by (``--group-by``); any run param with a dot
#: (``strategy.n_headings``, ``model.lr``) may be given too.
GROUP_KEYS = ("strategy", "K", "extractor", "dataset")

#: The run params behind the identity columns (not repeated as param columns).
IDENTITY_PARAMS = frozenset(identity.param for identity in IDENTITIES)


def check_group_keys(keys: Sequence[str], param: str = "group_by") -> None:
    """Raise :class:`ValueError` naming ``param`` unless every key is in :data:`GROUP_KEYS`
    or is a dotted run param (``seed`` is what groups average over, so it is refused)."""
    unknown = [key for key in keys if key not in GROUP_KEYS and "." not in key]
    if unknown:
        raise ValueError(
            f"{param} must be a list of {', '.join(GROUP_KEYS)} or run params such as "
            f"strategy.n_headings, got unknown {unknown}"
        )


def group_key_column(key: str) -> str:
    """The table column of a ``--group-by`` key: the short key itself, or the identity column a
    param stands for (``strategy.K`` → ``K``), or the param column."""
    for identity in IDENTITIES:
        if key == identity.param:
            return identity.key
    return key


def header_of(key: str) -> str:
    """Table header of an identity key or a param column."""
    return IDENTITY_BY_KEY[key].header if key in IDENTITY_BY_KEY else key

#: The paper's strategies first, in its order; any other strategy follows alphabetically.
STRATEGY_ORDER = ("time", "location", "time_appearance", "location_appearance")

#: Written for a missing value.
MISSING = "–"


def format_value(column: MetricColumn, value: float) -> str:
    """``column.fmt(value)``, or :data:`MISSING` for NaN / None."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return MISSING
    return column.fmt(float(value))


def format_mean_std(column: MetricColumn, mean: float, std: float) -> str:
    """``"31.6% ± 1.2%"``; just the mean where the std is NaN (one run)."""
    text = format_value(column, mean)
    if text == MISSING or std is None or math.isnan(std):
        return text
    return f"{text} ± {column.fmt(float(std))}"


def strategy_sort_key(name: str) -> tuple[int, str]:
    """Sort key putting the paper's strategies first, in its order."""
    if name in STRATEGY_ORDER:
        return (STRATEGY_ORDER.index(name), "")
    return (len(STRATEGY_ORDER), str(name))
