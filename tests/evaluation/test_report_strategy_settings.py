"""A strategy's own settings (params only some strategies have) are implied by the strategy
column: the report shows them only where they vary within a strategy. Runs logged to a real
MLflow SQLite store and read back by ``build_report``."""

from __future__ import annotations

import numpy as np
import pytest
from mlflow.entities import Metric, Param
from mlflow.tracking import MlflowClient

from vpcframe.report.build import ReportOptions, build_report

LR = "model.lr"
KMEANS = "strategy.kmeans"
N_INIT = "strategy.n_init"


def _log(client, experiment_id, strategy, seed, extra, sr5):
    run = client.create_run(experiment_id, run_name=f"{strategy} seed={seed}")
    params = {"strategy.name": strategy, "strategy.K": "50", "seed": str(seed),
              "extractor.name": "colorhist", "dataset.name": "synthetic", **extra}
    metrics = {"partition/n_classes": 48.0, "test/sr_top5": sr5, "test/nsr_top1": 0.01,
               "test/loss": 3.0, "test/sr_top1": sr5 / 3, "test/n_valid": 100.0}
    client.log_batch(run.info.run_id, params=[Param(k, v) for k, v in params.items()],
                     metrics=[Metric(k, float(v), 0, 0) for k, v in metrics.items()])
    client.set_terminated(run.info.run_id, "FINISHED")


@pytest.fixture
def store(tmp_path):
    """``plain``: location (no k-means settings) and time_appearance (kmeans=full, n_init=3),
    two seeds each, the same lr. ``varied``: the same plus a time_appearance run with
    kmeans=minibatch and location runs at another lr."""
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    client = MlflowClient(uri)
    rng = np.random.default_rng(0)
    ta = {KMEANS: "full", N_INIT: "3", LR: "0.001"}
    for name in ("plain", "varied"):
        exp = client.create_experiment(name, artifact_location=(tmp_path / name).as_uri())
        for seed in (0, 1):
            _log(client, exp, "location", seed, {LR: "0.001"}, rng.uniform(0.3, 0.6))
            _log(client, exp, "time_appearance", seed, ta, rng.uniform(0.3, 0.6))
        if name == "varied":
            _log(client, exp, "time_appearance", 0, {**ta, KMEANS: "minibatch"}, 0.5)
            _log(client, exp, "location", 0, {LR: "0.01"}, 0.4)
    return uri


def _report(uri, experiment, tmp_path, group_by=()):
    return build_report(ReportOptions(tracking_uri=uri, experiment=experiment,
                                      group_by=list(group_by), out_dir=tmp_path / experiment,
                                      plots=False))


def test_settings_of_one_strategy_are_no_columns_when_they_do_not_vary(store, tmp_path):
    runs = _report(store, "plain", tmp_path)
    assert {KMEANS, N_INIT, LR}.isdisjoint(runs.table.columns)
    assert "kmeans" not in runs.text and "n_init" not in runs.text

    grouped = _report(store, "plain", tmp_path, ["strategy"])
    assert grouped.table["strategy"].tolist() == ["location", "time_appearance"]
    assert grouped.table["n_runs"].tolist() == [2, 2]
    assert {KMEANS, N_INIT}.isdisjoint(grouped.table.columns)


def test_a_setting_that_varies_within_a_strategy_is_shown_and_splits_groups(store, tmp_path):
    grouped = _report(store, "varied", tmp_path, ["strategy"])
    table = grouped.table
    assert KMEANS in table.columns and LR in table.columns  # both vary within a strategy
    assert N_INIT not in table.columns  # constant within each strategy
    rows = list(zip(table["strategy"], table[KMEANS].fillna("-"), table[LR], table["n_runs"]))
    assert sorted(rows) == [("location", "-", "0.001", 2), ("location", "-", "0.01", 1),
                            ("time_appearance", "full", "0.001", 2),
                            ("time_appearance", "minibatch", "0.001", 1)]


def test_a_param_every_strategy_has_is_shown_when_it_differs_between_strategies(tmp_path):
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    client = MlflowClient(uri)
    exp = client.create_experiment("lr", artifact_location=(tmp_path / "art").as_uri())
    _log(client, exp, "location", 0, {LR: "0.001"}, 0.4)
    _log(client, exp, "time", 0, {LR: "0.01"}, 0.4)
    assert LR in _report(uri, "lr", tmp_path).table.columns


def test_without_the_strategy_as_a_key_its_settings_still_keep_groups_apart(store, tmp_path):
    """group_by=[K] alone: a strategy's settings still separate rows (never an average of runs
    whose params differ), as before."""
    runs = _report(store, "plain", tmp_path, ["K"]).table
    assert KMEANS in runs.columns and len(runs) == 2
    assert sorted(runs["n_runs"]) == [2, 2]
