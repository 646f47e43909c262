"""hydra/sweeper=vpc_optuna's study storage opened by several processes at the same instant (two
sweeper commands sharing ``hydra.sweeper.storage``), and a storage that cannot be opened at all."""

from __future__ import annotations

import sqlite3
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
        while time.time() < at:
            pass
        try:
            make_storage(url, cfg)
            print("ok", flush=True)
        except Exception as exc:
            print("failed", type(exc).__name__, str(exc).splitlines()[0], flush=True)
""")


def test_processes_opening_one_new_storage_at_once_all_open_it(tmp_path):
    import json

    # 3 processes, 4 new SQLite files, each file opened by all three at one instant (a busy spin,
    # so they start within microseconds); before the fix about a third of such opens failed.
    start = time.time() + 8  # after the three interpreters have imported optuna
    plan = [(f"sqlite:///{tmp_path / f'study{i}.db'}", start + 0.75 * i) for i in range(4)]
    procs = [subprocess.Popen([sys.executable, "-c", OPENER, json.dumps(plan)], text=True,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE) for _ in range(3)]
    results = [p.communicate(timeout=120) for p in procs]
    lines = [line for out, _ in results for line in out.splitlines()]
    assert lines == ["ok"] * 12, (lines, [err[-2000:] for _, err in results])
    assert all(p.returncode == 0 for p in procs)
    for url, _ in plan:
        with sqlite3.connect(url.removeprefix("sqlite:///")) as db:
            assert db.execute("select count(*) from alembic_version").fetchone() == (1,)
            assert db.execute("select count(*) from version_info").fetchone() == (1,)
    import optuna

    # and the storage is one Optuna can use
    study = optuna.create_study(storage=plan[0][0], study_name="after")
    study.optimize(lambda trial: trial.suggest_float("x", 0, 1), n_trials=2)
    assert len(optuna.load_study(study_name="after", storage=plan[0][0]).trials) == 2


def test_a_storage_that_cannot_be_opened_fails_at_once_without_retrying(tmp_path, monkeypatch):
    import sqlalchemy.exc

    slept: list[float] = []
    monkeypatch.setattr(studies.time, "sleep", slept.append)
    url = f"sqlite:///{tmp_path / 'no such folder' / 'optuna.db'}"
    with pytest.raises(sqlalchemy.exc.OperationalError, match="unable to open database file"):
        studies.make_storage(url, SimpleNamespace(heartbeat_interval=60, grace_period=120))
    assert slept == []
