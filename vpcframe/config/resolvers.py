"""OmegaConf resolvers used by vpcframe's configs (namespace ``vpc``)."""

from __future__ import annotations

from pathlib import Path
from urllib.parse import quote, unquote

from omegaconf import OmegaConf

SQLITE_PREFIX = "sqlite:///"
#: The default store's file name under ``paths.outputs`` (``tracking.uri``'s default).
DEFAULT_DATABASE = "mlflow.db"


def sqlite_uri(path: str) -> str:
    """``sqlite:///<absolute path, percent-encoded>`` for a path relative to the current folder.

    Every character but letters, digits, ``/`` and ``_.-~`` is percent-encoded (``?`` would
    start a query, ``#`` a fragment, a literal ``%20`` would be decoded to a space), so the
    database lands at ``path`` itself; SQLAlchemy and :func:`sqlite_path` decode it back."""
    return SQLITE_PREFIX + quote(str(Path(path).expanduser().resolve()), safe="/")


def sqlite_path(tracking_uri: str) -> Path | None:
    """The database file of a ``sqlite:///`` tracking URI, absolute, percent-escapes decoded
    and any ``?query`` dropped; ``None`` for other URIs and for an in-memory database. The one
    place that reads a SQLite URI (the store lock, the artifact folder, the reachability check
    and the report all use it)."""
    if not tracking_uri.startswith(SQLITE_PREFIX):
        return None
    path = unquote(tracking_uri[len(SQLITE_PREFIX):].split("?", 1)[0])
    if path in ("", ":memory:"):
        return None
    return Path(path).expanduser().resolve()


def abspath(path: str) -> str:
    return str(Path(path).expanduser().resolve())


def register_resolvers() -> None:
    """Register the ``vpc.*`` resolvers (idempotent)."""
    for name, fn in {"vpc.sqlite_uri": sqlite_uri, "vpc.abspath": abspath}.items():
        if not OmegaConf.has_resolver(name):
            OmegaConf.register_new_resolver(name, fn)
