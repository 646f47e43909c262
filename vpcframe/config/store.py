"""Puts the schema and every installed plugin's config dataclass into Hydra's ConfigStore.

``strategy=<name>`` then works for any installed plugin, with no yaml: the node stored as
``strategy/<name>`` is the plugin's own dataclass (with ``name`` set), so its keys and types are
checked at composition. A plugin that fails to load is stored as a bare ``{name: ...}`` node: a
run that selects it fails with the registry's :class:`PluginLoadError`, and no other run notices.
"""

from __future__ import annotations

import logging

from hydra.core.config_store import ConfigStore

from vpcframe.config.resolvers import register_resolvers
from vpcframe.config.schema import RootConfig
from vpcframe.plugins.registry import KINDS, PluginLoadError, PluginRegistry, get_registry

log = logging.getLogger(__name__)

SCHEMA_NAME = "vpcframe_schema"


def register_configs(registry: PluginRegistry | None = None) -> list[PluginLoadError]:
    """Register resolvers, the root schema and all plugin configs; return the load errors."""
    register_resolvers()
    registry = registry or get_registry()
    cs = ConfigStore.instance()
    cs.store(name=SCHEMA_NAME, node=RootConfig)
    errors: list[PluginLoadError] = []
    for kind, spec in KINDS.items():
        # Metrics are chosen as a list (metrics=[sr,nsr,...]); each lands in its own key.
        for name in registry.names(kind):
            package = f"metrics.{name}" if kind == "metric" else None
            try:
                cls = registry.load(kind, name)
                node = cls.config_class(name=name)
            except PluginLoadError as exc:
                errors.append(exc)
                node = {"name": name}
            cs.store(group=spec.config_group, name=name, node=node, package=package)
    return errors
