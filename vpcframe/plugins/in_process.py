"""Plugins registered from Python (notebooks, quick experiments): ``@register("strategy",
"mine")`` or ``register("strategy", "mine", Mine)``, seen at once by every registry of this
process (distribution ``in-process``), hence by runs started from it, not by launchers that start
other processes (docs/PLUGINS.md, 'In-process plugins'). Registering a name again replaces it."""

from __future__ import annotations

import re
from typing import Any

from vpcframe.plugins.contracts import PLUGIN_BASES
from vpcframe.plugins.validity import check_plugin_class

_NAME = re.compile(r"[a-z][a-z0-9_]*")
_REGISTERED: dict[str, dict[str, type]] = {}
_generation = 0


def register(kind: str, name: str, cls: type | None = None) -> Any:
    """Register ``cls`` as the ``kind`` plugin ``name`` for this process and return it; without
    ``cls``, return a class decorator doing the same.

    Raises:
        ValueError: an unknown kind, or a name that is not a lower-case identifier.
        TypeError: ``cls`` is not a valid plugin of ``kind`` (its base class, a ``config_class``
            dataclass with defaults, the plugin API version): checked now, not at the first run.
    """
    if kind not in PLUGIN_BASES:
        raise ValueError(f"register: unknown plugin kind {kind!r}; kinds: {', '.join(PLUGIN_BASES)}")
    if not _NAME.fullmatch(str(name)):
        raise ValueError(f"register: the name must be a lower-case identifier (letters, digits, _), "
                         f"got {name!r}")

    def add(target: type) -> type:
        global _generation
        check_plugin_class(kind, target)
        _REGISTERED.setdefault(kind, {})[name] = target
        _generation += 1
        return target

    return add if cls is None else add(cls)


def registered(kind: str) -> dict[str, type]:
    """The classes registered in-process for ``kind``, by name."""
    return dict(_REGISTERED.get(kind, {}))


def unregister(kind: str, name: str) -> None:
    """Forget an in-process registration (no error when there is none)."""
    global _generation
    if _REGISTERED.get(kind, {}).pop(name, None) is not None:
        _generation += 1


def generation() -> int:
    """A counter raised by every (un)registration: a registry rescans when it changed."""
    return _generation
