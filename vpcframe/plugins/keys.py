"""Strict plugin config keys: a key that is not a field of the plugin's config dataclass is an
error naming the plugin, its distribution, the valid keys and the closest ones.

Used twice: by :func:`vpcframe.plugins.registry.to_plugin_config` (so no code path can drop a
key silently) and by :mod:`vpcframe.config.plugin_overrides` on the command-line overrides, before Hydra
composes (so ``+strategy.n_heading=3`` and ``strategy.n_heading=3`` fail the same way).
"""

from __future__ import annotations

import dataclasses
import difflib
from collections.abc import Iterable


class UnknownPluginKeyError(ValueError):
    """A config key that the plugin's config dataclass does not have."""

    def __init__(self, where: str, key: str, kind: str, name: str, distribution: str,
                 config_class: type, valid: list[str]) -> None:
        self.where, self.key, self.valid = where, key, valid
        self.kind, self.name, self.distribution = kind, name, distribution
        close = difflib.get_close_matches(key, valid, n=3, cutoff=0.6)
        lowered = [v for v in valid if v.lower() == key.lower() and v not in close]
        close = lowered + close
        hint = f"; did you mean {' or '.join(map(repr, close))}?" if close else ""
        super().__init__(
            f"{where}: {key!r} is not a parameter of {kind} plugin {name!r} "
            f"({distribution}, config {config_class.__name__}); valid keys: "
            f"{', '.join(valid)}{hint}"
        )


def config_fields(config_class: type) -> list[str]:
    """The field names of a plugin config dataclass, in declaration order."""
    return [f.name for f in dataclasses.fields(config_class)]


def check_keys(keys: Iterable[str], config_class: type, *, prefix: str, kind: str, name: str,
               distribution: str) -> None:
    """Raise :class:`UnknownPluginKeyError` for the first of ``keys`` not a field of
    ``config_class``; ``prefix`` is the config path of the section (``strategy``,
    ``metrics.sr``) used to name the key."""
    valid = config_fields(config_class)
    for key in keys:
        if key not in valid:
            where = f"{prefix}.{key}" if prefix else key
            raise UnknownPluginKeyError(where, key, kind, name, distribution, config_class, valid)
