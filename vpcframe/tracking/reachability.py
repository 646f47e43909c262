"""Check at the start of a job that ``tracking.uri`` can be reached, with a short timeout.

MLflow's own client retries an unreachable server for minutes and then fails with its own
traceback; a job checks first and fails with one line naming ``tracking.uri``.

Contract of :func:`check_tracking_uri` (``timeout_s`` seconds at most, one attempt):

- ``http(s)://``: one ``GET <uri>/health``; any HTTP answer (even 401/404) counts as reachable,
  a refused connection, unknown host or timeout does not.
- ``postgresql``/``mysql``/``mssql`` (SQLAlchemy URIs): a TCP connection to host:port.
- ``sqlite:///<path>``: the database's folder exists or can be created, and is writable.
- anything else (``databricks``, plugin schemes): not checked.

Raises :class:`TrackingUnreachableError` (its message has the URI with credentials masked).
"""

from __future__ import annotations

import os
import socket
import time
from urllib.parse import urlsplit

from vpcframe.config.resolvers import sqlite_path
from vpcframe.tracking.redact import redact_uri

#: Default timeout of the check, in seconds (the issue's budget is 15 s in all).
DEFAULT_TIMEOUT_S = 10.0

_DB_PORTS = {"postgresql": 5432, "postgres": 5432, "mysql": 3306, "mssql": 1433}


class TrackingUnreachableError(RuntimeError):
    """``tracking.uri`` cannot be used (the message says why and names the key)."""


def _fail(uri: str, reason: str) -> TrackingUnreachableError:
    return TrackingUnreachableError(
        f"tracking.uri={redact_uri(uri)} is unreachable: {reason} (start the tracking server, or "
        f"set tracking.uri / MLFLOW_TRACKING_URI to a reachable store)"
    )


def _check_http(uri: str, timeout_s: float) -> None:
    import requests

    url = uri.rstrip("/") + "/health"
    auth = None
    user, password = os.environ.get("MLFLOW_TRACKING_USERNAME"), os.environ.get(
        "MLFLOW_TRACKING_PASSWORD")
    if user and password:
        auth = (user, password)
    t0 = time.monotonic()
    try:
        requests.get(url, timeout=(timeout_s / 2, timeout_s / 2), auth=auth, allow_redirects=False)
    except requests.exceptions.Timeout:
        raise _fail(uri, f"no answer within {time.monotonic() - t0:.0f} s") from None
    except requests.exceptions.RequestException as err:
        reason = type(err).__name__
        cause = getattr(err, "args", ())
        if cause:
            text = str(cause[0])
            # Keep the last, most specific part ("[Errno 111] Connection refused").
            reason = text.rsplit(":", 1)[-1].strip(" ')\"") or reason
        raise _fail(uri, redact_uri(reason)) from None


def _check_tcp(uri: str, scheme: str, timeout_s: float) -> None:
    parts = urlsplit(uri)
    host = parts.hostname
    if not host:  # a socket path or driver default: leave it to the driver
        return
    port = parts.port or _DB_PORTS[scheme]
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            pass
    except OSError as err:
        raise _fail(uri, f"cannot connect to {host}:{port} ({err.strerror or err})") from None


def _check_sqlite(uri: str) -> None:
    database = sqlite_path(uri)
    if database is None:
        return
    folder = database.parent
    existing = folder
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise _fail(uri, f"{existing} is not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise _fail(uri, f"folder {existing} is not writable")


def check_tracking_uri(uri: str, timeout_s: float = DEFAULT_TIMEOUT_S) -> None:
    """Raise :class:`TrackingUnreachableError` unless ``uri`` answers (see module docstring)."""
    scheme = uri.split("://", 1)[0].lower() if "://" in uri else ""
    base = scheme.split("+", 1)[0]
    if scheme in ("http", "https"):
        _check_http(uri, timeout_s)
    elif base in _DB_PORTS:
        _check_tcp(uri, base, timeout_s)
    elif scheme == "sqlite":
        _check_sqlite(uri)


__all__ = ["DEFAULT_TIMEOUT_S", "TrackingUnreachableError", "check_tracking_uri"]
