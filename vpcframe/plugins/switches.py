"""Which installed distributions' plugins are switched off, and the ``NAME@DIST`` selector.

* ``VPCFRAME_DISABLE_PLUGINS=dist1,dist2`` (environment) and ``plugins.disable=[dist1,dist2]``
  (config, see :func:`vpcframe.config.plugin_overrides.apply_plugin_switches`) switch every
  plugin of those distributions off, as pytest's ``-p no:NAME`` does. Names compare as pip
  compares them (case, ``-``, ``_`` and ``.`` alike). vpcframe's own built-ins cannot be
  switched off: a third party that takes a built-in's name is selected with ``NAME@DIST``.
* ``NAME@DIST`` (``strategy=travel@my-dist``) picks the registration of ``NAME`` by ``DIST``
  when several distributions register ``NAME``.
"""

from __future__ import annotations

import os
import re

#: The environment variable listing the distributions to switch off (comma-separated).
DISABLE_ENV = "VPCFRAME_DISABLE_PLUGINS"
#: The distribution of the built-in plugins, which cannot be switched off.
BUILTIN_DIST = "vpcframe"
#: The pseudo-distribution of plugins registered in-process (``vpcframe.api.register``).
IN_PROCESS_DIST = "in-process"


def normalize_dist(name: str) -> str:
    """A distribution name as pip compares it (PEP 503): lower case, runs of ``-_.`` as ``-``."""
    return re.sub(r"[-_.]+", "-", name.strip()).lower()


def parse_dist_list(text: str | None) -> list[str]:
    """``"a, b,,c"`` → ``["a", "b", "c"]`` (normalized, empty items dropped)."""
    return [normalize_dist(part) for part in (text or "").split(",") if part.strip()]


def disabled_distributions() -> frozenset[str]:
    """The normalized distribution names ``$VPCFRAME_DISABLE_PLUGINS`` switches off (the
    built-in ``vpcframe`` is never among them)."""
    return frozenset(d for d in parse_dist_list(os.environ.get(DISABLE_ENV)) if d != BUILTIN_DIST)


def split_selector(name: str) -> tuple[str, str | None]:
    """``"travel@my-dist"`` → ``("travel", "my-dist")``; ``"travel"`` → ``("travel", None)``."""
    base, at, dist = name.partition("@")
    return (base, dist) if at else (name, None)
