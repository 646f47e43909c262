"""Plugins registered from Python, not from an entry point: for notebooks and quick experiments.

    from vpcframe.api import register

    @register("strategy", "mine")
    class Mine(Strategy): ...

    register("metric", "my_score", MyScore)      # the same, as a call

A registered class joins the process-wide registry at once (its distribution is shown as
``in-process``), so ``strategy=mine`` works in any run started *from this process*:
``vpcframe.cli.app.main()``, ``hydra.compose`` + the pipeline, and Hydra's basic launcher, which
runs a sweep's jobs in the same process. Launchers that start new processes (joblib, submitit,
SLURM) do not see it: give such plugins an entry point (``docs/PLUGINS.md``). Registering a name
again in-process replaces the earlier class (re-running a notebook cell); a name an installed
distribution registers too is a clash like any other (``NAME@in-process`` picks this one).
"""

from __future__ import annotations

import re
from typing import Any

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
    from vpcframe.plugins.registry import KINDS, _check_plugin

    if kind not in KINDS:
        raise ValueError(f"register: unknown plugin kind {kind!r}; kinds: {', '.join(KINDS)}")
    if not _NAME.fullmatch(str(name)):
        raise ValueError(f"register: the name must be a lower-case identifier (letters, digits, _), "
                         f"got {name!r}")

    def add(target: type) -> type:
        global _generation
        _check_plugin(kind, target)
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
