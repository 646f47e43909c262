"""Entry-point plugin registry.

Plugins are found with :func:`importlib.metadata.entry_points` in four groups and loaded lazily,
by name, on first use. The built-in plugins are registered through vpcframe's own
``[project.entry-points]``, exactly like a third-party distribution's: there is no other way in.

Failure modes are reported, never swallowed:

* an unknown name raises :class:`UnknownPluginError`, listing the names available for the kind;
* a plugin whose import fails (or that is not a valid plugin, or that declares another
  ``plugin_api_version`` than :data:`vpcframe.api.PLUGIN_API_VERSION`) raises
  :class:`PluginLoadError` naming its distribution, version, entry point and the exception;
  other plugins are unaffected;
* each entry point is judged on its own, whatever was loaded before: the modules a failed
  import left half-imported in ``sys.modules`` (under the plugin's top-level package) are
  removed, so a package whose ``__init__`` imports a broken sibling fails the same way for
  every entry point, in any order.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib.metadata as metadata
import sys
import traceback
from dataclasses import dataclass
from typing import Any

from vpcframe.api import PLUGIN_API_VERSION
from vpcframe.plugins.contracts import PLUGIN_BASES, PluginConfig
from vpcframe.plugins.keys import check_keys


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


class PluginError(Exception):
    """Base of the registry's errors."""


class UnknownPluginError(PluginError, KeyError):
    """No plugin of that kind has that name."""

    def __init__(self, kind: str, name: str, available: list[str]) -> None:
        self.kind, self.name, self.available = kind, name, available
        names = ", ".join(available) if available else "(none installed)"
        group = KINDS[kind].entry_point_group if kind in KINDS else "?"
        super().__init__(
            f"unknown {kind} plugin {name!r}; available {kind} plugins: {names} "
            f"(entry-point group {group!r})"
        )

    def __str__(self) -> str:  # KeyError would repr() the message
        return str(self.args[0])


class PluginLoadError(PluginError):
    """A registered plugin could not be imported or is not a valid plugin of its kind."""

    def __init__(self, info: "PluginInfo") -> None:
        self.info = info
        super().__init__(
            f"{info.kind} plugin {info.name!r} from distribution {info.distribution} "
            f"(entry point {info.value!r}) is broken: {info.error}"
        )


@dataclass(frozen=True)
class PluginInfo:
    """What the registry knows of one plugin. ``error`` is ``None`` for a working plugin."""

    kind: str
    name: str
    value: str
    dist_name: str
    dist_version: str
    error: str | None = None

    @property
    def distribution(self) -> str:
        return f"{self.dist_name}=={self.dist_version}"

    @property
    def ok(self) -> bool:
        return self.error is None


def _dist_of(ep: metadata.EntryPoint) -> tuple[str, str]:
    dist = getattr(ep, "dist", None)
    if dist is None:
        return "unknown", "?"
    return dist.metadata["Name"] or "unknown", dist.version or "?"


def _check_plugin(kind: str, obj: Any) -> None:
    """Raise TypeError if ``obj`` is not a valid plugin class of ``kind``."""
    base = PLUGIN_BASES[kind]
    if not (isinstance(obj, type) and issubclass(obj, base)):
        raise TypeError(f"{obj!r} is not a subclass of {base.__module__}.{base.__qualname__}")
    config_class = getattr(obj, "config_class", None)
    if not (
        isinstance(config_class, type)
        and dataclasses.is_dataclass(config_class)
        and issubclass(config_class, PluginConfig)
    ):
        raise TypeError(f"{obj.__qualname__}.config_class must be a dataclass derived from PluginConfig")
    try:
        config_class()
    except TypeError as exc:
        raise TypeError(
            f"{obj.__qualname__}.config_class() must be constructible with no arguments "
            f"(give every field a default): {exc}"
        ) from exc
    declared = getattr(obj, "plugin_api_version", None)
    if declared is not None and declared != PLUGIN_API_VERSION:
        raise TypeError(
            f"{obj.__qualname__} declares plugin_api_version={declared!r}, but this vpcframe "
            f"provides plugin API version {PLUGIN_API_VERSION}; install a vpcframe with plugin "
            f"API {declared!r} or a release of the plugin written for API {PLUGIN_API_VERSION}"
        )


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


class PluginRegistry:
    """Lazy view of the installed plugins. Cheap to create; imports a plugin only when asked."""

    def __init__(self) -> None:
        self._entry_points: dict[str, dict[str, metadata.EntryPoint]] | None = None
        self._conflicts: dict[tuple[str, str], list[str]] = {}
        self._loaded: dict[tuple[str, str], type] = {}
        self._errors: dict[tuple[str, str], PluginInfo] = {}

    # -- discovery --------------------------------------------------------------------------
    def _scan(self) -> dict[str, dict[str, metadata.EntryPoint]]:
        if self._entry_points is None:
            found: dict[str, dict[str, metadata.EntryPoint]] = {}
            for kind, spec in KINDS.items():
                by_name: dict[str, metadata.EntryPoint] = {}
                for ep in metadata.entry_points(group=spec.entry_point_group):
                    previous = by_name.get(ep.name)
                    if previous is not None and previous.value != ep.value:
                        self._conflicts.setdefault((kind, ep.name), [_fmt_ep(previous)]).append(
                            _fmt_ep(ep)
                        )
                        continue
                    by_name.setdefault(ep.name, ep)
                found[kind] = dict(sorted(by_name.items()))
            self._entry_points = found
        return self._entry_points

    def _kind(self, kind: str) -> PluginKind:
        if kind not in KINDS:
            raise ValueError(f"unknown plugin kind {kind!r}; kinds: {', '.join(KINDS)}")
        return KINDS[kind]

    def names(self, kind: str) -> list[str]:
        """Registered names of ``kind``, sorted (broken plugins included)."""
        self._kind(kind)
        return list(self._scan()[kind])

    def distribution(self, kind: str, name: str) -> str:
        """``dist==version`` of the plugin registered as ``name`` (without loading it)."""
        name_, version = _dist_of(self._entry_point(kind, name))
        return f"{name_}=={version}"

    def info(self, kind: str, name: str) -> PluginInfo:
        """Distribution facts of one plugin, loading it to tell whether it works."""
        ep = self._entry_point(kind, name)
        dist_name, dist_version = _dist_of(ep)
        try:
            self.load(kind, name)
        except PluginLoadError as exc:
            return exc.info
        return PluginInfo(kind, name, ep.value, dist_name, dist_version)

    def describe(self) -> list[PluginInfo]:
        """One :class:`PluginInfo` per registered plugin of every kind, loading each."""
        return [self.info(kind, name) for kind in KINDS for name in self.names(kind)]

    def _entry_point(self, kind: str, name: str) -> metadata.EntryPoint:
        self._kind(kind)
        eps = self._scan()[kind]
        if name not in eps:
            raise UnknownPluginError(kind, name, list(eps))
        return eps[name]

    # -- loading ----------------------------------------------------------------------------
    def load(self, kind: str, name: str) -> type:
        """The plugin class registered as ``name`` under ``kind``, imported on first use."""
        key = (kind, name)
        if key in self._loaded:
            return self._loaded[key]
        if key in self._errors:
            raise PluginLoadError(self._errors[key])
        ep = self._entry_point(kind, name)
        dist_name, dist_version = _dist_of(ep)
        try:
            if key in self._conflicts:
                raise RuntimeError(
                    "several distributions register this name with different targets: "
                    + "; ".join(self._conflicts[key])
                )
            obj = _load_isolated(ep)
            _check_plugin(kind, obj)
        except Exception as exc:  # a broken plugin must never take the registry down
            detail = "".join(traceback.format_exception_only(type(exc), exc)).strip()
            info = PluginInfo(kind, name, ep.value, dist_name, dist_version, error=detail)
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
        merged = OmegaConf.merge(OmegaConf.structured(config_class), config)
    except OmegaConfBaseException as exc:
        key = getattr(exc, "full_key", None) or "?"
        where = f"{prefix}.{key}" if prefix else key
        message = str(exc).splitlines()[0]
        raise ValueError(f"{where}: {message} (config class {config_class.__name__})") from None
    return OmegaConf.to_object(merged)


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


def _fmt_ep(ep: metadata.EntryPoint) -> str:
    name, version = _dist_of(ep)
    return f"{name}=={version} -> {ep.value}"


_default: PluginRegistry | None = None


def get_registry(refresh: bool = False) -> PluginRegistry:
    """The process-wide registry; ``refresh=True`` rescans entry points (e.g. after an install)."""
    global _default
    if _default is None or refresh:
        _default = PluginRegistry()
    return _default
