"""The registry's errors, one line each saying what to do, and :class:`PluginInfo`."""

from __future__ import annotations

import difflib
from dataclasses import dataclass

from vpcframe.plugins.switches import DISABLE_ENV

#: kind → entry-point group (as the registry's KINDS; this module stays a leaf).
GROUPS = {"dataset": "vpcframe.datasets", "strategy": "vpcframe.strategies",
          "extractor": "vpcframe.extractors", "metric": "vpcframe.metrics"}


def did_you_mean(name: str, choices: list[str]) -> str:
    """``"; did you mean 'location'?"`` for the close ones among ``choices`` (a clash's sides,
    ``NAME@DIST``, count as ``NAME``), else ``""``."""
    bases = list(dict.fromkeys(c.partition("@")[0] for c in choices))
    close = difflib.get_close_matches(name.partition("@")[0], bases, n=3, cutoff=0.6)
    return f"; did you mean {' or '.join(map(repr, close))}?" if close else ""


def selector(kind: str, name: str) -> str:
    """The override that chooses plugin ``name`` of ``kind`` (``strategy=x``, ``metrics=[...,x]``)."""
    return f"metrics=[...,{name}]" if kind == "metric" else f"{kind}={name}"


@dataclass(frozen=True)
class PluginInfo:
    """One registration: ``error`` (``None``: it works), ``disabled`` (its distribution is
    switched off), ``clash`` (the ``NAME@DIST`` selecting it when ``name`` is shared)."""

    kind: str
    name: str
    value: str
    dist_name: str
    dist_version: str
    error: str | None = None
    disabled: bool = False
    clash: str | None = None

    @property
    def distribution(self) -> str:
        return f"{self.dist_name}=={self.dist_version}" if self.dist_version else self.dist_name

    @property
    def ok(self) -> bool:
        return self.error is None


class PluginError(Exception):
    """Base of the registry's errors."""


class UnknownPluginError(PluginError, KeyError):
    """No (enabled) plugin of that kind has that name."""

    def __init__(self, kind: str, name: str, available: list[str],
                 disabled_by: list[str] = ()) -> None:
        self.kind, self.name, self.available = kind, name, available
        self.disabled_by = list(disabled_by)
        names = ", ".join(available) if available else "(none installed)"
        off = (f"; it is registered by {', '.join(disabled_by)}, switched off by "
               f"{DISABLE_ENV} / plugins.disable") if disabled_by else ""
        super().__init__(
            f"unknown {kind} plugin {name!r}{off}; available {kind} plugins: {names} "
            f"(entry-point group {GROUPS.get(kind, '?')!r}){did_you_mean(name, available)}"
        )

    def __str__(self) -> str:  # KeyError would repr() the message
        return str(self.args[0])


class PluginLoadError(PluginError):
    """A registered plugin could not be imported or is not a valid plugin of its kind."""

    def __init__(self, info: PluginInfo) -> None:
        self.info = info
        super().__init__(
            f"{info.kind} plugin {info.name!r} from distribution {info.distribution} "
            f"(entry point {info.value!r}) is broken: {info.error}"
        )


class PluginClashError(PluginError):
    """Several enabled distributions register the same name: the plain name chooses none."""

    def __init__(self, kind: str, name: str, sides: list[PluginInfo]) -> None:
        self.kind, self.name, self.sides = kind, name, sides
        listed = "; ".join(f"{s.distribution} ({s.value})" for s in sides)
        picks = " or ".join(selector(kind, f"{name}@{s.dist_name}") for s in sides)
        offs = " or ".join(f"{DISABLE_ENV}={s.dist_name}" for s in sides if s.dist_name != "vpcframe")
        super().__init__(
            f"{kind} plugin name {name!r} is registered by {len(sides)} distributions: {listed}. "
            f"Choose one with {picks}; or switch a distribution off with {offs} "
            f"(or plugins.disable=[DIST]); see docs/PLUGINS.md, 'Name clashes'"
        )
