"""hydra/sweeper=vpc_optuna's study storage opened by several processes at the same instant (two
sweeper commands sharing ``hydra.sweeper.storage``; SQLite, and PostgreSQL as the ``postgres``
tests start it), and a storage that cannot be opened at all."""

from __future__ import annotations

import subprocess
import sys
import textwrap
import time
from types import SimpleNamespace

import pytest
from hydra_plugins.vpcframe_optuna_sweeper import study as studies

#: A process that opens each of its argument URLs through ``make_storage`` at the given instant.
OPENER = textwrap.dedent("""
    import json, sys, time
    from types import SimpleNamespace
    from hydra_plugins.vpcframe_optuna_sweeper.study import make_storage

    cfg = SimpleNamespace(heartbeat_interval=60, grace_period=120)
    for url, at in json.loads(sys.argv[1]):
        time.sleep(max(0.0, at - time.time() - 0.05))
        while time.time() < at:  # the last 50 ms spun, so the processes start together
            pass
        try:
            make_storage(url, cfg)
            print("ok", flush=True)
        except Exception as exc:
            print("failed", type(exc).__name__, str(exc).splitlines()[0], flush=True)
""")


def _open_at_once(urls: list[str]) -> None:
    """3 processes open each of ``urls`` (new storages) at one instant, the next one 0.75 s later
    (the last 50 ms in a busy spin, so they start within microseconds): every open succeeds, and
    each storage holds one schema stamp and one version row. Before the fix about a third of such
    opens failed ("table ... already exists", a duplicate ``alembic_version`` row, on PostgreSQL
    a duplicate ``pg_type`` entry)."""
    import json

    import sqlalchemy

    start = time.time() + 8  # after the three interpreters have imported optuna
    plan = [(url, start + 0.75 * i) for i, url in enumerate(urls)]
    procs = [subprocess.Popen([sys.executable, "-c", OPENER, json.dumps(plan)], text=True,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE) for _ in range(3)]
    results = [p.communicate(timeout=120) for p in procs]
    lines = [line for out, _ in results for line in out.splitlines()]
    assert lines == ["ok"] * (3 * len(urls)), (lines, [err[-2000:] for _, err in results])
    assert all(p.returncode == 0 for p in procs)
    for url in urls:
        engine = sqlalchemy.create_engine(url)
        with engine.connect() as db:
            for table in ("alembic_version", "version_info"):
                assert db.execute(sqlalchemy.text(f"select count(*) from {table}")).scalar() == 1
        engine.dispose()
    import optuna

    # and the storage is one Optuna can use
    study = optuna.create_study(storage=urls[0], study_name="after")
    study.optimize(lambda trial: trial.suggest_float("x", 0, 1), n_trials=2)
    assert len(optuna.load_study(study_name="after", storage=urls[0]).trials) == 2


def test_processes_opening_one_new_sqlite_storage_at_once_all_open_it(tmp_path):
    _open_at_once([f"sqlite:///{tmp_path / f'study{i}.db'}" for i in range(4)])


@pytest.mark.slow  # starts PostgreSQL: make test-long
@pytest.mark.postgres
def test_processes_opening_one_new_postgresql_storage_at_once_all_open_it(mlflow_server):
    _open_at_once([mlflow_server.create_database(f"optuna_race_{i}") for i in range(3)])


def test_a_storage_that_cannot_be_opened_fails_at_once_without_retrying(tmp_path, monkeypatch):
    import sqlalchemy.exc

    slept: list[float] = []
    monkeypatch.setattr(studies.time, "sleep", slept.append)
    url = f"sqlite:///{tmp_path / 'no such folder' / 'optuna.db'}"
    with pytest.raises(sqlalchemy.exc.OperationalError, match="unable to open database file"):
        studies.make_storage(url, SimpleNamespace(heartbeat_interval=60, grace_period=120))
    assert slept == []
