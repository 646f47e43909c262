"""Calling into a plugin: an exception raised inside a plugin's method is wrapped in a
:class:`PluginCallError` whose one-line message names the plugin kind, its name, its
distribution (``dist==version``) and the call, with the original exception chained
(``raise ... from exc``), so a bug in a plugin is never mistaken for one in vpcframe.

    with plugin_call(strategy, "partition(poses, features, seed)"):
        labels = strategy.partition(poses, features, seed)
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

from vpcframe.plugins.registry import PluginError, UnknownPluginError, get_registry


class PluginCallError(PluginError, RuntimeError):
    """An exception escaped from a plugin's method (the original one is ``__cause__``)."""

    def __init__(self, kind: str, name: str, distribution: str, call: str,
                 exc: BaseException) -> None:
        self.kind, self.name, self.distribution, self.call = kind, name, distribution, call
        detail = " ".join(str(exc).split()) or "(no message)"
        super().__init__(f"{kind} plugin {name!r} ({distribution}) failed in {call}: "
                         f"{type(exc).__name__}: {detail}")


class PluginValueError(PluginCallError, ValueError):
    """A ``ValueError`` (bad input the plugin rejected) escaped from a plugin's method; still a
    ``ValueError``, so callers that handle bad input keep working."""


def plugin_identity(plugin: Any) -> tuple[str, str, str]:
    """``(kind, name, dist==version)`` of a constructed plugin (its config's ``name``)."""
    kind = str(getattr(plugin, "kind", "plugin"))
    config = getattr(plugin, "config", None)
    name = str(getattr(config, "name", "") or type(plugin).__name__)
    try:
        distribution = get_registry().distribution(kind, name)
    except (UnknownPluginError, ValueError):  # constructed by hand, not from an entry point
        distribution = f"{type(plugin).__module__}.{type(plugin).__qualname__}"
    return kind, name, distribution


@contextlib.contextmanager
def plugin_call(plugin: Any, call: str) -> Iterator[None]:
    """Run the body as a call into ``plugin``; wrap any :class:`Exception` it raises (a
    :class:`PluginCallError` from a nested call passes through unchanged). A ``ValueError``
    becomes a :class:`PluginValueError`, which is both."""
    try:
        yield
    except PluginCallError:
        raise
    except Exception as exc:
        kind, name, distribution = plugin_identity(plugin)
        error = PluginValueError if isinstance(exc, ValueError) else PluginCallError
        raise error(kind, name, distribution, call, exc) from exc
