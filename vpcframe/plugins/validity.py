"""Whether a class is a valid plugin of a kind (the registry's and ``register``'s check)."""

from __future__ import annotations

import dataclasses
from typing import Any

from vpcframe.plugins.contracts import PLUGIN_BASES, PluginConfig
from vpcframe.plugins.version import PLUGIN_API_VERSION


def check_plugin_class(kind: str, obj: Any) -> None:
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
