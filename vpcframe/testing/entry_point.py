"""The registration half of the contract: a plugin is found by its name, as a run finds it."""

from __future__ import annotations

import dataclasses
from typing import Any

from vpcframe.plugins.contracts import PLUGIN_BASES, PluginConfig
from vpcframe.plugins.registry import KINDS, PluginError, get_registry
from vpcframe.plugins.version import PLUGIN_API_VERSION


def check_entry_point(kind: str, name: str) -> type:
    """Return the ``kind`` plugin class registered as ``name`` (``NAME@DIST`` for one side of
    a clash), loaded through a freshly scanned registry as ``vpcframe kind=name`` would load it.
    ``AssertionError`` (naming the plugin) unless it is selectable, declares
    ``plugin_api_version = PLUGIN_API_VERSION``, has a ``PluginConfig`` dataclass as
    ``config_class``, and ``vpcframe kind=name`` composes and builds it."""
    from hydra import compose, initialize_config_module

    from vpcframe.config.store import register_configs

    assert kind in KINDS, f"kind must be one of {', '.join(KINDS)}, got {kind!r}"
    registry = get_registry(refresh=True)
    try:
        cls = registry.load(kind, name)
        distribution = registry.distribution(kind, name)
    except PluginError as exc:
        raise AssertionError(f"{kind} plugin {name!r} cannot be selected: {exc}") from None
    where = f"{kind} plugin {name!r} ({distribution}, {cls.__module__}.{cls.__qualname__})"
    assert issubclass(cls, PLUGIN_BASES[kind]), f"{where} is not a {PLUGIN_BASES[kind].__name__}"
    declared = getattr(cls, "plugin_api_version", None)
    assert declared == PLUGIN_API_VERSION, \
        (f"{where} declares plugin_api_version={declared!r}; set plugin_api_version = "
         f"vpcframe.api.PLUGIN_API_VERSION ({PLUGIN_API_VERSION})")
    config_class = cls.config_class
    assert dataclasses.is_dataclass(config_class) and issubclass(config_class, PluginConfig), \
        f"{where}: config_class must be a dataclass derived from PluginConfig"
    register_configs(registry)
    group = KINDS[kind].config_group
    choice = f"metrics=[{name}]" if kind == "metric" else f"{group}={name}"
    with initialize_config_module(version_base="1.3", config_module="vpcframe.conf"):
        cfg = compose(config_name="config", overrides=[choice])
    section = cfg.metrics[name] if kind == "metric" else cfg[group]
    plugin = registry.create(kind, section)
    assert isinstance(plugin, cls) and isinstance(plugin.config, config_class), \
        f"{where}: `vpcframe {choice}` built {type(plugin).__qualname__} with {type(plugin.config)}"
    return cls


def create_plugin(kind: str, name: str, **params: Any) -> Any:
    """The ``kind`` plugin registered as ``name``, built through the registry with ``params``
    as a run builds it (the config dataclass validates them; an unknown key is a ``ValueError``
    listing the valid ones)."""
    return get_registry().create(kind, {"name": name, **params})
