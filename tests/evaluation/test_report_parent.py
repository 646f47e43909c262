"""The sweep's parent run carries its result (issue #21), read back from a real MLflow store:
Table 1 as its description, ``<group>/<metric>_mean|_std|_n`` metrics, every run of a resumed
sweep (the earlier runs it reused too); the labels and tags that tell runs apart in the UI."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from hydra import compose, initialize_config_module
from mlflow.entities import Metric, Param
from mlflow.tracking import MlflowClient
from omegaconf import OmegaConf

from vpcframe.config.store import register_configs
from vpcframe.report.build import ReportOptions, build_report
from vpcframe.tracking import names
from vpcframe.tracking.sweep_labels import (
    MAX_TITLE_LENGTH,
    job_params,
    job_tags,
    note_reused_run,
    reused_run_ids,
    session_tags,
    sweep_overrides,
    sweep_title,
    swept_keys,
)

PAPER = ("time", "location", "time_appearance", "location_appearance")


def _child(client, experiment_id, strategy, seed, parent=None):
    tags = {names.PARENT_RUN_TAG: parent} if parent else {}
    run = client.create_run(experiment_id, run_name=f"{strategy} K=10 seed={seed}", tags=tags)
    rng = np.random.default_rng(abs(hash((strategy, seed))) % 2**32)
    metrics = {"partition/n_classes": float(8 + seed), "test/sr_top5": rng.uniform(0.2, 0.6),
               "test/sr_top1": rng.uniform(0.05, 0.2), "test/nsr_top1": rng.uniform(0.001, 0.02),
               "test/loss": rng.uniform(2, 4), "test/loc_median_m": rng.uniform(5, 80)}
    params = {"strategy.name": strategy, "strategy.K": "10", "seed": str(seed),
              "extractor.name": "colorhist", "dataset.name": "synthetic"}
    client.log_batch(run.info.run_id, params=[Param(k, v) for k, v in params.items()],
                     metrics=[Metric(k, v, 0, 0) for k, v in metrics.items()])
    client.set_terminated(run.info.run_id, "FINISHED")
    return client.get_run(run.info.run_id)


@pytest.fixture
def resumed_sweep(tmp_path):
    """A sweep of the 4 paper strategies × seeds 0, 1 that was interrupted after time and
    location had finished, then rerun: the second parent has 4 children (the appearance
    strategies) and reused the 4 earlier runs (as each skipped job records it)."""
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    client = MlflowClient(uri)
    experiment = client.create_experiment("vpcframe", artifact_location=str(tmp_path / "art"))
    first = client.create_run(experiment, run_name="sweep", tags={names.SWEEP_PARENT_TAG: "true"})
    earlier = [_child(client, experiment, s, seed, first.info.run_id)
               for s in PAPER[:2] for seed in (0, 1)]
    client.set_terminated(first.info.run_id, "KILLED")
    second = client.create_run(experiment, run_name="sweep", tags={names.SWEEP_PARENT_TAG: "true"})
    parent = second.info.run_id
    for run in earlier:
        note_reused_run(client, run, parent)
    now = [_child(client, experiment, s, seed, parent) for s in PAPER[2:] for seed in (0, 1)]
    client.set_terminated(parent, "FINISHED")
    return uri, client, parent, earlier, now


def test_a_resumed_sweeps_report_has_every_job_and_says_how_many_came_from_earlier_runs(
        resumed_sweep, tmp_path):
    uri, client, parent, earlier, now = resumed_sweep
    assert reused_run_ids(client.get_run(parent).data.tags) == sorted(r.info.run_id for r in earlier)
    report = build_report(ReportOptions(tracking_uri=uri, parent_run=parent, group_by=["strategy"],
                                        out_dir=tmp_path / "report", plots=False))
    assert report.selection.earlier == 4 and len(report.selection.runs) == 8
    assert sorted(report.table["strategy"]) == sorted(PAPER)
    assert report.table["n_runs"].tolist() == [2, 2, 2, 2]
    assert "finished runs: 8 (4 from earlier runs, reused by tracking.skip_completed)" in report.text


def test_the_parent_gets_table1_as_description_and_mean_std_n_per_strategy(resumed_sweep, tmp_path):
    uri, client, parent, earlier, now = resumed_sweep
    build_report(ReportOptions(tracking_uri=uri, parent_run=parent, out_dir=tmp_path / "r",
                               plots=False))  # no --group-by: the summary groups by strategy
    run = client.get_run(parent)
    metrics = run.data.metrics
    by_strategy = {}
    for child in [*earlier, *now]:
        by_strategy.setdefault(child.data.params["strategy.name"], []).append(child.data.metrics)
    for strategy, runs in by_strategy.items():
        for metric in names.HEADLINE_METRICS:
            values = [m[metric] for m in runs]
            assert metrics[f"{strategy}/{metric}_mean"] == pytest.approx(np.mean(values))
            assert metrics[f"{strategy}/{metric}_std"] == pytest.approx(np.std(values, ddof=1))
            assert metrics[f"{strategy}/{metric}_n"] == 2
    assert len(metrics) == 4 * len(names.HEADLINE_METRICS) * 3  # nothing else
    note = run.data.tags[names.NOTE_TAG]
    assert "4 of them from earlier runs" in note
    rows = [line for line in note.splitlines() if line.startswith("| ") and "---" not in line]
    assert [row.split("|")[1].strip() for row in rows] == ["Strategy", *PAPER]  # paper order
    assert "%" in rows[1] and "±" in rows[1]
    assert {a.path for a in client.list_artifacts(parent, "report")} >= {"report/report.md"}
    # the saved UI view it links to: every run of the sweep, grouped by strategy
    view = run.data.tags[names.UI_VIEW_TAG]
    assert f"]({view})" in note and view.endswith(f"viewStateShareKey=vpcframe-{parent}")
    saved = client.get_experiment(run.info.experiment_id).tags[f"mlflow.sharedViewState.vpcframe-{parent}"]
    state = json.loads(saved)
    assert state["groupBy"]["groupByKeys"] == [{"mode": "tag", "groupByData": "vpcframe.strategy"}]
    assert all(r.info.run_id in state["searchFilter"] for r in [*earlier, *now])


def test_group_labels_keep_other_keys_and_only_characters_mlflow_accepts(tmp_path):
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    client = MlflowClient(uri)
    experiment = client.create_experiment("vpcframe", artifact_location=str(tmp_path / "art"))
    parent = client.create_run(experiment, run_name="sweep", tags={names.SWEEP_PARENT_TAG: "true"})
    for k in ("10", "20"):
        run = _child(client, experiment, "grid/heading", 0, parent.info.run_id)
        client.log_param(run.info.run_id, "strategy.cell_m", k)
    build_report(ReportOptions(tracking_uri=uri, parent_run=parent.info.run_id, plots=False,
                               out_dir=tmp_path / "r"))
    keys = set(client.get_run(parent.info.run_id).data.metrics)
    assert "grid_heading_cell_m-10/test/sr_top5_mean" in keys
    assert "grid_heading_cell_m-20/test/sr_top5_n" in keys
    assert all(re.fullmatch(r"[\w.\- :/]+", key) for key in keys)


@pytest.mark.parametrize("task, own, title", [
    (["experiment=paper_table1"], {"strategy": ",".join(PAPER), "seed": "0,1,2"},
     "paper_table1 · 12 jobs"),
    (["strategy=time,location", "seed=0,1,2,3"], None, "sweep strategy×seed · 8 jobs"),
    (["experiment=tune_k", "strategy.K=range(10,50,10)"], {"seed": "0,1"}, "tune_k K · 8 jobs"),
    (["strategy.K=interval(5,50)"], None, "sweep K"),  # Optuna: the sweeper knows the count
    ([], None, "sweep · 1 job"),
])
def test_the_parent_run_name_says_what_the_sweep_is(task, own, title):
    assert sweep_title(task, own) == title


def test_an_optuna_sweep_is_named_by_its_trials():
    own = {"strategy.K": "int(interval(10, 200))", "strategy.n_appearance": "int(interval(2, 16))"}
    assert sweep_title(["experiment=tune_k"], own, n_trials=12) == "tune_k · 12 trials"
    assert swept_keys(sweep_overrides(["experiment=tune_k"], own)) == list(own)


def test_a_long_sweep_title_keeps_its_job_count():
    title = sweep_title(["experiment=paper_table1", *(f"strategy.option_{i}=1,2" for i in range(6))])
    assert len(title) == MAX_TITLE_LENGTH and title.endswith("… · 64 jobs")


def test_swept_keys_merge_the_sweepers_params_with_the_command_line():
    overrides = sweep_overrides(["seed=0,1", "strategy.K=10"], {"strategy": "a,b", "seed": "5,6,7"})
    assert overrides == ["strategy=a,b", "seed=0,1", "strategy.K=10"]  # the command line wins
    assert swept_keys(overrides) == ["strategy", "seed"]


def _resolved(*overrides):
    register_configs()
    with initialize_config_module("vpcframe.conf", version_base="1.3"):
        cfg = compose("config", overrides=list(overrides))
    return OmegaConf.to_container(cfg, resolve=True)


def test_job_params_hold_what_changes_results_and_only_the_strategys_own_settings():
    time_params = job_params(_resolved("strategy=time"))
    appearance = job_params(_resolved("strategy=time_appearance"))
    for key in ("strategy.name", "strategy.K", "seed", "extractor.name", "dataset.name",
                "trainer.max_epochs", "model.lr", "metrics.sr.name", "gt.max_distance_m"):
        assert key in time_params
    assert not any(k.startswith(("paths.", "tracking.", "plots.")) for k in time_params)
    assert "trainer.num_threads" not in time_params and "data.num_workers" not in time_params
    assert "strategy.kmeans" in appearance and "strategy.kmeans" not in time_params
    assert {k for k in time_params if not k.startswith("strategy.")} == \
        {k for k in appearance if not k.startswith("strategy.")}
    assert time_params["strategy"] == "time" and appearance["extractor"] == appearance["extractor.name"]
    assert len(time_params) <= 65


def test_job_tags_group_by_strategy_seed_sweep_and_the_other_swept_keys():
    resolved = _resolved("strategy=time", "seed=3", "strategy.K=20")
    parent = {names.SWEEP_TAG: "sweep K×seed · 4 jobs", names.SWEPT_KEYS_TAG: "strategy.K,seed"}
    assert job_tags(resolved, parent) == {
        "vpcframe.strategy": "time", "vpcframe.seed": "3", "vpcframe.sweep": "sweep K×seed · 4 jobs",
        "vpcframe.strategy.K": "20"}
    assert job_tags(resolved, None) == {"vpcframe.strategy": "time", "vpcframe.seed": "3"}


def test_session_values_are_tags_and_cache_counters_are_system_tags():
    tags = session_tags({"data/train_images": 250.0, "data/test_camera": 5.0,
                         "data/train_n_decoded": 250.0, "data/test_n_decoded": 0.0})
    assert tags == {"data/train_images": "250", "data/test_camera": "5",
                    "system/train_n_decoded": "250", "system/test_n_decoded": "0"}
