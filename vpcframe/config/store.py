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


#: What the last :func:`register_configs` stored: (ConfigStore, what it stored, its errors).
_last_stored: tuple[ConfigStore, tuple, list[PluginLoadError]] | None = None


def register_configs(registry: PluginRegistry | None = None) -> list[PluginLoadError]:
    """Register resolvers, the root schema and all plugin configs; return the load errors.

    A second call that would store the same nodes (the same plugin classes, in the same
    ConfigStore, its schema still there) stores nothing again: the console script registers
    before it checks the command line, and that check registers too.
    """
    global _last_stored
    register_resolvers()
    registry = registry or get_registry()
    cs = ConfigStore.instance()
    nodes: list[tuple[str, str, type | None, str | None]] = []  # group, name, class, package
    errors: list[PluginLoadError] = []
    for kind, spec in KINDS.items():
        # Metrics are chosen as a list (metrics=[sr,nsr,...]); each lands in its own key.
        for name in registry.names(kind):
            package = f"metrics.{name}" if kind == "metric" else None
            cls: type | None = None
            try:
                cls = registry.load(kind, name)
            except PluginLoadError as exc:
                errors.append(exc)
            nodes.append((spec.config_group, name, cls, package))
    stored = tuple(nodes)
    if (_last_stored is not None and _last_stored[0] is cs and _last_stored[1] == stored
            and f"{SCHEMA_NAME}.yaml" in cs.repo):
        return list(_last_stored[2])
    cs.store(name=SCHEMA_NAME, node=RootConfig)
    for group, name, cls, package in nodes:
        node = cls.config_class(name=name) if cls is not None else {"name": name}
        cs.store(group=group, name=name, node=node, package=package)
    _last_stored = (cs, stored, list(errors))
    return errors
