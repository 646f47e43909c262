"""A local SQLite store never left half-created (docs/RELIABILITY.md, "A full disk").

:func:`create_sqlite_store` runs MLflow's migrations in a temporary file beside the store and
renames it into place; a full disk meanwhile is ``OSError(ENOSPC)`` naming the store.
:func:`repair_sqlite_store` handles a store MLflow cannot open. Call both under the store's
file lock (:func:`vpcframe.tracking.store.prepare_store`).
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
from vpcframe.tracking.space_reserve import disk_full

log = logging.getLogger(__name__)


class StoreUnusableError(TrackingUnreachableError):
    """An existing SQLite store holding runs cannot be opened (the message says what to do)."""


def _forget_engine(uri: str) -> None:
    """Drop MLflow's cached engine of ``uri`` (its pooled connections point at that file)."""
    from mlflow.store.tracking.sqlalchemy_store import SqlAlchemyStore

    engine = SqlAlchemyStore._engine_map.pop(uri, None)
    if engine is not None:
        engine.dispose()


def create_sqlite_store(database: Path) -> None:
    """Create the missing store ``database`` whole (see the module docstring)."""
    from mlflow.store.tracking import DEFAULT_LOCAL_FILE_AND_ARTIFACT_PATH
    from mlflow.store.tracking.sqlalchemy_store import SqlAlchemyStore

    database = Path(database)
    storage.remove_temporaries(database.parent, database.stem)  # left by killed creators
    tmp = storage.temporary_path(database)
    uri = sqlite_uri(str(tmp))
    # MLflow logs each failing statement with its traceback; the error is reported here, once.
    mlflow_db_log = logging.getLogger("mlflow.store.db.utils")
    level = mlflow_db_log.level
    mlflow_db_log.setLevel(logging.CRITICAL)
    try:
        SqlAlchemyStore(uri, DEFAULT_LOCAL_FILE_AND_ARTIFACT_PATH)  # all the migrations
        _forget_engine(uri)
        storage.publish(tmp, database)
    except (MlflowException, OSError, sqlite3.Error) as exc:
        if disk_full(exc):
            raise OSError(errno.ENOSPC, "No space left on device", str(database)) from exc
        raise
    finally:
        mlflow_db_log.setLevel(level)
        _forget_engine(uri)
        for leftover in (tmp, tmp.with_name(tmp.name + "-journal")):
            leftover.unlink(missing_ok=True)


def repair_sqlite_store(database: Path, tracking_uri: str, error: BaseException) -> None:
    """After MLflow failed to open ``database`` with ``error``: move a store that holds no run
    aside and create it anew (one warning line), so the caller can open it again.

    Raises:
        StoreUnusableError: the store holds runs (it is left untouched).
    """
    _forget_engine(tracking_uri)
    if disk_full(error):
        raise OSError(errno.ENOSPC, "No space left on device", str(database)) from error
    text = str(error).lower()
    if "locked" in text or "busy" in text:  # in use, not broken
        raise error
    database = Path(database)
    reason = " ".join(str(error).split("\n", 1)[0].split())[:200]
    try:
        with sqlite3.connect(f"{database.as_uri()}?mode=ro", uri=True) as conn:
            runs = int(conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0])
    except sqlite3.Error:  # no runs table: nothing to keep
        runs = 0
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
    create_sqlite_store(database)


__all__ = ["StoreUnusableError", "create_sqlite_store", "repair_sqlite_store"]
