"""Entry-point plugin registry (docs/PLUGINS.md).

Plugins are found with :func:`importlib.metadata.entry_points` in four groups (built-ins through
vpcframe's own entry points, like any distribution's), plus those registered in-process
(``vpcframe/plugins/in_process.py``), and loaded lazily, by name. Failures are reported, never
swallowed (``vpcframe/plugins/errors.py``): an unknown name lists the names and the close ones;
a name several enabled distributions register (a built-in's included) is a clash, selected per
side as ``NAME@DIST``; distributions in ``$VPCFRAME_DISABLE_PLUGINS`` are left out; a plugin
that fails to import, is not a valid plugin or declares another ``plugin_api_version`` raises
:class:`PluginLoadError` naming its distribution and the exception, and no other plugin is
affected: the modules a failed import left in ``sys.modules`` are removed, so each entry point
is judged afresh, in any order.
"""

from __future__ import annotations

import functools
import importlib.metadata as metadata
import sys
import traceback
import warnings
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vpcframe.plugins import in_process
from vpcframe.plugins.contracts import PluginConfig
from vpcframe.plugins.errors import (  # noqa: F401  (re-exported: their historical home)
    PluginClashError,
    PluginError,
    PluginInfo,
    PluginLoadError,
    UnknownPluginError,
)
from vpcframe.plugins.keys import check_keys
from vpcframe.plugins.switches import (
    IN_PROCESS_DIST,
    disabled_distributions,
    normalize_dist,
    split_selector,
)
from vpcframe.plugins.validity import check_plugin_class as _check_plugin


@dataclass(frozen=True)
class PluginKind:
    """One plugin kind: its entry-point group and the Hydra config group its configs go to."""

    name: str
    entry_point_group: str
    config_group: str


KINDS: dict[str, PluginKind] = {
    "dataset": PluginKind("dataset", "vpcframe.datasets", "dataset"),
    "strategy": PluginKind("strategy", "vpcframe.strategies", "strategy"),
    "extractor": PluginKind("extractor", "vpcframe.extractors", "extractor"),
    "metric": PluginKind("metric", "vpcframe.metrics", "metrics"),
}


def _dist_of(ep: metadata.EntryPoint) -> tuple[str, str]:
    dist = getattr(ep, "dist", None)
    if dist is None:
        return "unknown", "?"
    return dist.metadata["Name"] or "unknown", dist.version or "?"


def _load_isolated(ep: metadata.EntryPoint) -> Any:
    """``ep.load()``; on failure, forget the modules of the plugin's top-level package that the
    attempt left in ``sys.modules``, so that the next entry point is judged afresh."""
    top = ep.value.split(":", 1)[0].strip().split(".", 1)[0]
    before = set(sys.modules)
    try:
        return ep.load()
    except BaseException:
        if top != "vpcframe":
            for module in set(sys.modules) - before:
                if module == top or module.startswith(top + "."):
                    del sys.modules[module]
        raise


@dataclass(frozen=True)
class _Registration:
    """One (kind, name) registration: an entry point, or a class registered in-process."""

    name: str
    value: str
    dist_name: str
    dist_version: str
    ep: metadata.EntryPoint | None = None
    obj: type | None = None

    def info(self, kind: str, **extra: Any) -> PluginInfo:
        return PluginInfo(kind, self.name, self.value, self.dist_name, self.dist_version, **extra)


def _registration_of(ep: metadata.EntryPoint) -> _Registration:
    dist_name, dist_version = _dist_of(ep)
    return _Registration(ep.name, ep.value, dist_name, dist_version, ep=ep)


class PluginRegistry:
    """Lazy view of the installed plugins. Cheap to create; imports a plugin only when asked.

    ``disabled``: distribution names to leave out (default: ``$VPCFRAME_DISABLE_PLUGINS``).
    Names are the plain entry-point names, or ``NAME@DIST`` to pick one side of a clash.
    """

    def __init__(self, disabled: Iterable[str] | None = None) -> None:
        self.disabled = (disabled_distributions() if disabled is None
                         else frozenset(normalize_dist(d) for d in disabled))
        self._all: dict[str, dict[str, list[_Registration]]] | None = None
        self._generation = -1
        self._loaded: dict[tuple[str, ...], type] = {}
        self._errors: dict[tuple[str, ...], PluginInfo] = {}

    # -- discovery --------------------------------------------------------------------------
    def _scan(self) -> dict[str, dict[str, list[_Registration]]]:
        """Every registration, by kind and name, disabled ones included (distinct targets
        only: one distribution seen twice on ``sys.path`` is one registration)."""
        if self._all is None or self._generation != in_process.generation():
            self._generation = in_process.generation()
            found: dict[str, dict[str, list[_Registration]]] = {}
            for kind, spec in KINDS.items():
                by_name: dict[str, list[_Registration]] = {}
                regs = [_registration_of(ep) for ep in metadata.entry_points(group=spec.entry_point_group)]
                regs += [_Registration(name, f"{obj.__module__}:{obj.__qualname__}", IN_PROCESS_DIST, "",
                                       obj=obj) for name, obj in in_process.registered(kind).items()]
                for reg in regs:
                    same = by_name.setdefault(reg.name, [])
                    if not any(r.value == reg.value and r.obj is reg.obj for r in same):
                        same.append(reg)
                found[kind] = dict(sorted(by_name.items()))
            self._all = found
        return self._all

    def _kind(self, kind: str) -> PluginKind:
        if kind not in KINDS:
            raise ValueError(f"unknown plugin kind {kind!r}; kinds: {', '.join(KINDS)}")
        return KINDS[kind]

    def _enabled(self, kind: str, name: str) -> list[_Registration]:
        self._kind(kind)
        return [r for r in self._scan()[kind].get(name, [])
                if normalize_dist(r.dist_name) not in self.disabled]

    def clashes(self, kind: str) -> dict[str, list[PluginInfo]]:
        """The names of ``kind`` that several enabled distributions register, with each side."""
        self._kind(kind)
        out = {}
        for name in self._scan()[kind]:
            sides = self._enabled(kind, name)
            if len(sides) > 1:
                out[name] = [r.info(kind, clash=f"{name}@{r.dist_name}") for r in sides]
        return out

    def names(self, kind: str) -> list[str]:
        """Selectable names of ``kind``, sorted (broken plugins included): each unambiguous
        name, and ``NAME@DIST`` for every side of a clash."""
        self._kind(kind)
        out = []
        for name in self._scan()[kind]:
            sides = self._enabled(kind, name)
            out += [name] if len(sides) == 1 else [f"{name}@{r.dist_name}" for r in sides]
        return sorted(out)

    def _resolve(self, kind: str, name: str) -> _Registration:
        base, dist = split_selector(name)
        sides = self._enabled(kind, base)
        if dist is not None:
            picked = [r for r in sides if normalize_dist(r.dist_name) == normalize_dist(dist)]
            if picked:
                return picked[0]
        elif len(sides) == 1:
            return sides[0]
        elif sides:
            raise PluginClashError(kind, base, [r.info(kind) for r in sides])
        off = [r.info(kind).distribution for r in self._scan()[kind].get(base, []) if r not in sides]
        raise UnknownPluginError(kind, name, self.names(kind), off)

    def distribution(self, kind: str, name: str) -> str:
        """``dist==version`` of the plugin selected by ``name`` (without loading it)."""
        return self._resolve(kind, name).info(kind).distribution

    def info(self, kind: str, name: str) -> PluginInfo:
        """Distribution facts of one plugin, loading it to tell whether it works."""
        reg = self._resolve(kind, name)
        try:
            self.load(kind, name)
        except PluginLoadError as exc:
            return exc.info
        return reg.info(kind)

    def describe(self) -> list[PluginInfo]:
        """One :class:`PluginInfo` per registration of every kind (each enabled one loaded;
        disabled ones and the sides of clashes marked as such)."""
        infos = []
        for kind in KINDS:
            clashes = self.clashes(kind)
            for name, regs in self._scan()[kind].items():
                for reg in regs:
                    if normalize_dist(reg.dist_name) in self.disabled:
                        infos.append(reg.info(kind, disabled=True))
                        continue
                    pick = f"{name}@{reg.dist_name}" if name in clashes else name
                    error = self.info(kind, pick).error
                    infos.append(reg.info(kind, error=error, clash=pick if name in clashes else None))
        return infos

    # -- loading ----------------------------------------------------------------------------
    def load(self, kind: str, name: str) -> type:
        """The plugin class selected by ``name`` (``NAME`` or ``NAME@DIST``) under ``kind``,
        imported on first use."""
        reg = self._resolve(kind, name)
        key = (kind, reg.name, reg.dist_name, reg.value if reg.obj is None else str(id(reg.obj)))
        if key in self._loaded:
            return self._loaded[key]
        if key in self._errors:
            raise PluginLoadError(self._errors[key])
        try:
            obj = reg.obj if reg.obj is not None else _load_isolated(reg.ep)
            _check_plugin(kind, obj)
        except Exception as exc:  # a broken plugin must never take the registry down
            detail = "".join(traceback.format_exception_only(type(exc), exc)).strip()
            info = reg.info(kind, error=detail)
            self._errors[key] = info
            raise PluginLoadError(info) from exc
        self._loaded[key] = obj
        return obj

    def create(self, kind: str, config: Any) -> Any:
        """Construct the plugin named by ``config.name`` with ``config``.

        ``config`` may be the plugin's dataclass config or an OmegaConf node composed from it
        (Hydra's ``cfg.strategy``); a node is converted to the dataclass, which validates it.
        """
        name = _config_name(config)
        cls = self.load(kind, name)
        prefix = f"metrics.{name}" if kind == "metric" else KINDS[kind].config_group
        return cls(to_plugin_config(cls, config, prefix=prefix,
                                    distribution=self.distribution(kind, name)))


def _config_name(config: Any) -> str:
    name = config.get("name") if hasattr(config, "get") else getattr(config, "name", None)
    if not name:
        raise ValueError(f"a plugin config needs a 'name' (the entry-point name), got {config!r}")
    return str(name)


def to_plugin_config(cls: type, config: Any, prefix: str = "",
                     distribution: str = "") -> PluginConfig:
    """Convert ``config`` (dataclass, dict or OmegaConf node) to ``cls.config_class``.

    A key the dataclass does not have raises :class:`~vpcframe.plugins.keys.UnknownPluginKeyError`
    (a ``ValueError``) naming ``<prefix>.<key>``, the plugin, its ``distribution``, the valid
    keys and the close ones; a value of the wrong type raises ``ValueError`` naming the key as
    ``<prefix>.<key>`` (e.g. ``strategy.K``). No key is ever dropped.
    """
    from omegaconf import DictConfig, OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    config_class = cls.config_class
    if isinstance(config, config_class):
        return config
    if not isinstance(config, (DictConfig, dict)):
        raise TypeError(f"cannot make a {config_class.__name__} from {type(config).__name__}")
    check_keys([str(k) for k in config.keys()], config_class, prefix=prefix,
               kind=getattr(cls, "kind", "plugin"), name=str(config.get("name") or "?"),
               distribution=distribution or _module_distribution(cls))
    try:
        # to_object resolves interpolations (${oc.env:...}): a bad value fails there too
        return OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(config_class), config))
    except OmegaConfBaseException as exc:
        key = getattr(exc, "full_key", None) or "?"
        where = f"{prefix}.{key}" if prefix else key
        message = str(exc).splitlines()[0]
        raise ValueError(f"{where}: {message} (config class {config_class.__name__})") from None


@functools.lru_cache(maxsize=None)
def _distributions_of(top: str) -> tuple[str, ...]:
    """Distributions providing the top-level package ``top`` (scanning them all is slow)."""
    return tuple(metadata.packages_distributions().get(top, []))


def _module_distribution(cls: type) -> str:
    """``dist==version`` of the distribution providing ``cls``'s top-level package, if known."""
    top = cls.__module__.split(".", 1)[0]
    for dist_name in _distributions_of(top):
        try:
            return f"{dist_name}=={metadata.version(dist_name)}"
        except metadata.PackageNotFoundError:
            continue
    return "unknown distribution"


_default: PluginRegistry | None = None
#: vpcframe's package folder and the checkout's test folder: callers there are not warned.
_INTERNAL = (Path(__file__).resolve().parents[1], Path(__file__).resolve().parents[2] / "tests")


def _internal(filename: str) -> bool:
    path = Path(filename).resolve()
    return any(path.is_relative_to(root) for root in _INTERNAL)



def get_registry(refresh: bool = False) -> PluginRegistry:
    """The process-wide registry; ``refresh=True`` rescans entry points (e.g. after an install,
    or after ``$VPCFRAME_DISABLE_PLUGINS`` changed). Internal: a caller outside vpcframe gets a
    ``DeprecationWarning`` naming the public replacement."""
    global _default
    if not _internal(sys._getframe(1).f_code.co_filename):
        warnings.warn("vpcframe.plugins.registry.get_registry is internal; use "
                      "vpcframe.testing.check_entry_point(kind, name) / create_plugin(kind, name, "
                      "**params) in tests and vpcframe.api.register(kind, name, cls) to add a "
                      "plugin in-process", DeprecationWarning, stacklevel=2)
    if _default is None or refresh:
        _default = PluginRegistry()
    return _default
