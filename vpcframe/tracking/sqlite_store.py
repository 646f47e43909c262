"""A local SQLite store that is never left half-created (docs/RELIABILITY.md, "disk full").

MLflow creates a SQLite store by running ~100 schema migrations in the database file itself;
a full disk (or a kill) in the middle leaves a file that every later run fails to open
(``duplicate column name: last_seen_timestamp``), even once space is freed. Here:

- :func:`create_sqlite_store` creates a missing store in a temporary file beside it
  (:func:`vpcframe.storage.temporary_path`), migrates it completely, then renames it into
  place (:func:`vpcframe.storage.publish`): the store exists whole or not at all. A full disk
  during creation is ``OSError(ENOSPC)`` naming the database (one line, nothing left behind).
- An existing store that MLflow cannot open is diagnosed (:func:`repair_sqlite_store`): one
  that holds no run (left by an interrupted creation before this module existed) is moved
  aside to ``<name>.broken-<time>`` and created anew, with one warning line; one that holds
  runs is never touched: :class:`StoreUnusableError` names it and what to do, in one line.

Call it under the store's file lock (:func:`vpcframe.tracking.store.prepare_store` does).
"""

from __future__ import annotations

import errno
import logging
import sqlite3
import time
from pathlib import Path

from mlflow.exceptions import MlflowException

from vpcframe import storage
from vpcframe.config.resolvers import sqlite_uri
from vpcframe.tracking.reachability import TrackingUnreachableError
from vpcframe.tracking.redact import redact_uri

log = logging.getLogger(__name__)


class StoreUnusableError(TrackingUnreachableError):
    """An existing SQLite store holding runs cannot be opened (the message says what to do)."""


def _disk_full(exc: BaseException) -> bool:
    text = str(exc).lower()
    return "disk is full" in text or "no space left" in text or getattr(exc, "errno", 0) in (
        errno.ENOSPC, errno.EDQUOT)


def _open(uri: str) -> None:
    """Open (create / migrate) the store of ``uri`` once, then drop MLflow's cached engine, so
    that nothing keeps a connection to a file about to be renamed."""
    from mlflow.store.tracking import DEFAULT_LOCAL_FILE_AND_ARTIFACT_PATH
    from mlflow.store.tracking.sqlalchemy_store import SqlAlchemyStore

    try:
        SqlAlchemyStore(uri, DEFAULT_LOCAL_FILE_AND_ARTIFACT_PATH)
    finally:
        engine = SqlAlchemyStore._engine_map.pop(uri, None)
        if engine is not None:
            engine.dispose()


def _create(database: Path) -> None:
    """Create and fully migrate the store in a temporary file, then rename it to ``database``."""
    storage.remove_temporaries(database.parent, database.stem)  # left by killed creators
    tmp = storage.temporary_path(database)
    mlflow_db_log = logging.getLogger("mlflow.store.db.utils")
    level = mlflow_db_log.level
    # MLflow logs each failing statement with its traceback; the error is reported here, once.
    mlflow_db_log.setLevel(logging.CRITICAL)
    try:
        _open(sqlite_uri(str(tmp)))
        storage.publish(tmp, database)
    except (MlflowException, OSError, sqlite3.Error) as exc:
        if _disk_full(exc):
            raise OSError(errno.ENOSPC, "No space left on device", str(database)) from exc
        raise
    finally:
        mlflow_db_log.setLevel(level)
        for leftover in (tmp, tmp.with_name(tmp.name + "-journal")):
            leftover.unlink(missing_ok=True)


def _run_count(database: Path) -> int | None:
    """How many runs ``database`` holds (``None``: no ``runs`` table), read-only."""
    with sqlite3.connect(f"{database.as_uri()}?mode=ro", uri=True) as conn:
        try:
            return int(conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0])
        except sqlite3.OperationalError:
            return None


def create_sqlite_store(database: Path) -> None:
    """Create the missing store ``database`` whole (see the module docstring).

    Raises:
        OSError: ``ENOSPC`` naming ``database`` when the disk fills meanwhile (nothing is left).
    """
    _create(Path(database))


def repair_sqlite_store(database: Path, tracking_uri: str, error: BaseException) -> None:
    """After MLflow failed to open ``database`` with ``error``: move a store that holds no run
    aside and create it anew (one warning line), so the caller can open it again.

    Raises:
        StoreUnusableError: the store holds runs (it is left untouched).
    """
    from mlflow.store.tracking.sqlalchemy_store import SqlAlchemyStore

    engine = SqlAlchemyStore._engine_map.pop(tracking_uri, None)  # pooled on the broken file
    if engine is not None:
        engine.dispose()
    if _disk_full(error):
        raise OSError(errno.ENOSPC, "No space left on device", str(database)) from error
    text = str(error).lower()
    if "locked" in text or "busy" in text:  # in use, not broken
        raise error
    database = Path(database)
    reason = " ".join(str(error).split("\n", 1)[0].split())[:200]
    try:
        runs = _run_count(database)
    except sqlite3.Error:
        runs = None
    if runs:
        raise StoreUnusableError(
            f"tracking.uri={redact_uri(tracking_uri)}: the MLflow store {database} holds "
            f"{runs} runs but cannot be opened ({reason}); back it up, then try "
            f"`mlflow db upgrade {redact_uri(tracking_uri)}`, or move it away to start a "
            f"new store") from error
    aside = database.with_name(f"{database.name}.broken-{time.strftime('%Y%m%d-%H%M%S')}")
    database.replace(aside)
    log.warning("MLflow store %s was left half-created (%s) and holds no run: kept as %s, "
                "created anew", database, reason, aside.name)
    _create(database)


__all__ = ["StoreUnusableError", "create_sqlite_store", "repair_sqlite_store"]
