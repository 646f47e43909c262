"""``vpcframe --help`` in under a second: Hydra's help lists every config group twice (the
application's and Hydra's own), and each of its ~90 listing calls deep-copies the whole config
repository (~35 ms each with the plugins' schemas stored). For the one help process, the copy is
made once per (config name, overrides): the listing is the same, the printed help identical
(``tests/core/test_help_fast.py``).
"""

from __future__ import annotations

import functools

HELP_FLAGS = ("--help", "-h")


def wants_app_help(argv: list[str]) -> bool:
    return any(a in HELP_FLAGS for a in argv)


def share_repository_copies() -> bool:
    """Memoise Hydra's per-call repository copy for this process; ``False`` (and nothing
    changed) when this Hydra has no such method (the help is then only slower)."""
    try:
        from hydra._internal.config_loader_impl import ConfigLoaderImpl
    except ImportError:
        return False
    create = getattr(ConfigLoaderImpl, "_parse_overrides_and_create_caching_repo", None)
    if create is None or getattr(create, "vpcframe_shared", False):
        return create is not None
    made: dict[tuple, object] = {}

    @functools.wraps(create)
    def shared(self, config_name, overrides):
        key = (id(self), config_name, tuple(overrides))
        if key not in made:
            made[key] = create(self, config_name, overrides)
        return made[key]

    shared.vpcframe_shared = True
    ConfigLoaderImpl._parse_overrides_and_create_caching_repo = shared
    return True
