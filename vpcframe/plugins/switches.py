"""Switched-off distributions (``VPCFRAME_DISABLE_PLUGINS=a,b``; ``plugins.disable=[a,b]`` is
copied into it) and the ``NAME@DIST`` selector. Names compare as pip compares them; vpcframe's
own built-ins cannot be switched off (select a third party's side with ``NAME@DIST``)."""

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
