"""OmegaConf resolvers used by vpcframe's configs (namespace ``vpc``)."""

from __future__ import annotations

from pathlib import Path

from omegaconf import OmegaConf


def sqlite_uri(path: str) -> str:
    """``sqlite:///<absolute path>`` for a path relative to the current folder."""
    return "sqlite:///" + str(Path(path).expanduser().resolve())


def abspath(path: str) -> str:
    return str(Path(path).expanduser().resolve())


def register_resolvers() -> None:
    """Register the ``vpc.*`` resolvers (idempotent)."""
    for name, fn in {"vpc.sqlite_uri": sqlite_uri, "vpc.abspath": abspath}.items():
        if not OmegaConf.has_resolver(name):
            OmegaConf.register_new_resolver(name, fn)
