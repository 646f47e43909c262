"""The scale presets compose as documented; objective parsing; the config hash; the store lock."""

from __future__ import annotations

import multiprocessing as mp
from pathlib import Path

import pytest
from hydra import compose, initialize_config_module
from mlflow.tracking import MlflowClient
from omegaconf import OmegaConf

from vpcframe.config.digest import config_hash
from vpcframe.config.objective import parse_objective
from vpcframe.config.resolvers import sqlite_path
from vpcframe.config.store import register_configs
from vpcframe.tracking.completed import find_completed_run
from vpcframe.tracking.names import CONFIG_HASH_TAG
from vpcframe.tracking.store import lock_path, prepare_store


def composed(*overrides: str):
    register_configs()
    with initialize_config_module("vpcframe.conf", version_base="1.3"):
        return compose("config", overrides=list(overrides), return_hydra_config=True)


def test_paper_table1_is_four_strategies_by_three_seeds_at_one_k_with_a_report():
    cfg = composed("experiment=paper_table1")
    params = cfg.hydra.sweeper.params
    assert params.strategy.split(",") == ["time", "location", "time_appearance", "location_appearance"]
    assert params.seed.split(",") == ["0", "1", "2"]
    assert cfg.dataset.name == "synthetic" and cfg.dataset.preset == "default"
    assert cfg.tracking.report_at_end and list(cfg.tracking.report_group_by) == ["strategy"]
    assert cfg.tracking.skip_completed
    assert cfg.hydra.launcher.n_jobs == 2 and "joblib" in cfg.hydra.launcher._target_
    # one K for every strategy of the sweep
    ks = {composed("experiment=paper_table1", f"strategy={s}").strategy.K for s in params.strategy.split(",")}
    assert ks == {50}


def test_tune_k_uses_optuna_over_k_and_n_appearance_maximising_the_objective():
    cfg = composed("experiment=tune_k")
    sweeper = cfg.hydra.sweeper
    assert "optuna" in sweeper._target_.lower()
    assert sweeper.direction == "maximize"
    assert set(sweeper.params) == {"strategy.K", "strategy.n_appearance"}
    assert cfg.strategy.name == "location_appearance"
    assert cfg.tracking.objective == "test/sr_top5"


@pytest.mark.parametrize("trainer, gpus", [("gpu", 1), ("ddp", 2)])
def test_slurm_gpu_preset_starts_one_task_with_the_trainers_gpus(trainer, gpus):
    cfg = composed("hydra/launcher=slurm_gpu", f"trainer={trainer}")
    launcher = OmegaConf.to_container(cfg.hydra.launcher, resolve=True)
    assert launcher["_target_"].endswith("SlurmLauncher")
    assert launcher["tasks_per_node"] == 1 and launcher["gpus_per_node"] == gpus
    assert cfg.trainer.devices == gpus
    more = composed("hydra/launcher=slurm_gpu", "trainer=ddp", "trainer.devices=4")
    assert OmegaConf.to_container(more.hydra.launcher, resolve=True)["gpus_per_node"] == 4


def test_slurm_cpu_preset_and_ddp_presets():
    cfg = composed("hydra/launcher=slurm_cpu", "hydra.launcher.partition=debug")
    launcher = OmegaConf.to_container(cfg.hydra.launcher, resolve=True)
    assert launcher["partition"] == "debug" and launcher["tasks_per_node"] == 1
    assert launcher["gpus_per_node"] is None and launcher["cpus_per_task"] >= 1
    ddp = composed("trainer=ddp").trainer
    assert (ddp.accelerator, ddp.strategy, ddp.devices) == ("gpu", "ddp_spawn", 2)
    ddp_cpu = composed("trainer=ddp_cpu").trainer
    assert (ddp_cpu.accelerator, ddp_cpu.strategy, ddp_cpu.devices) == ("cpu", "ddp_spawn", 2)


def test_objective_parsing_and_value(caplog):
    assert parse_objective("test/sr_top5").value({"test/sr_top5": 0.25}) == 0.25
    loc = parse_objective("-test/loc_median_m")
    assert (loc.metric, loc.sign, loc.text) == ("test/loc_median_m", -1, "-test/loc_median_m")
    assert loc.value({"test/loc_median_m": 7.5}) == -7.5
    with caplog.at_level("WARNING"):
        assert parse_objective("test/nsr_top1").value({"test/sr_top5": 0.1}) is None
    assert "'test/nsr_top1' was not logged" in caplog.text and "test/sr_top5" in caplog.text
    for bad in ("", "sr_top5", "--test/x", "test/", "test/a b"):
        with pytest.raises(ValueError, match="tracking.objective: expected a logged metric key"):
            parse_objective(bad)


def test_bad_objective_fails_before_any_run(tmp_path):
    from scale_helpers import TINY, run_vpcframe

    proc = run_vpcframe([*TINY, "tracking.objective=sr top5"], tmp_path / "outputs",
                        tmp_path / "cache", timeout=300)
    assert proc.returncode != 0
    assert "tracking.objective: expected a logged metric key" in proc.stderr
    assert not (tmp_path / "cache").exists()  # nothing was loaded or generated


def test_config_hash_ignores_where_things_go_but_not_what_is_computed():
    base = {"seed": 0, "strategy": {"name": "time", "K": 5},
            "trainer": {"max_epochs": 1, "enable_progress_bar": True},
            "paths": {"outputs": "/a"}, "tracking": {"uri": "sqlite:///a.db", "skip_completed": False}}
    moved = {"tracking": {"uri": "http://x", "skip_completed": True}, "paths": {"outputs": "/b"},
             "trainer": {"enable_progress_bar": False, "max_epochs": 1},
             "strategy": {"K": 5, "name": "time"}, "seed": 0}
    assert config_hash(base) == config_hash(moved)
    assert config_hash(base) != config_hash({**base, "seed": 1})
    assert config_hash(base) != config_hash({**base, "strategy": {"name": "time", "K": 6}})
    assert config_hash(base) != config_hash({**base, "trainer": {"max_epochs": 2}})


def test_find_completed_run_takes_finished_runs_only(tmp_path):
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    experiment_id = prepare_store(uri, "exp")
    client = MlflowClient(uri)
    failed = client.create_run(experiment_id, tags={CONFIG_HASH_TAG: "abc"})
    client.set_terminated(failed.info.run_id, "FAILED")
    assert find_completed_run(client, experiment_id, "abc") is None
    done = client.create_run(experiment_id, tags={CONFIG_HASH_TAG: "abc"})
    client.log_metric(done.info.run_id, "test/sr_top5", 0.5)
    client.set_terminated(done.info.run_id, "FINISHED")
    found = find_completed_run(client, experiment_id, "abc")
    assert found.info.run_id == done.info.run_id and found.data.metrics == {"test/sr_top5": 0.5}
    assert find_completed_run(client, experiment_id, "other") is None


def _start_runs(uri: str, barrier, n: int, queue) -> None:
    from vpcframe.tracking.mlflow_run import start_job_run

    try:
        barrier.wait(timeout=60)
        for i in range(n):
            run = start_job_run(uri, "race", f"job {i}")
            run.log_metrics({"test/x": float(i)})
            run.end("FINISHED")
        queue.put("ok")
    except BaseException as exc:  # reported to the parent
        queue.put(f"{type(exc).__name__}: {exc}")


@pytest.mark.slow
def test_processes_starting_runs_at_once_on_a_fresh_sqlite_store(tmp_path):
    """Four processes open one fresh store and create its experiment at the same moment: the
    lock makes one of them migrate and create; every run ends FINISHED."""
    database = tmp_path / "fresh" / "mlflow.db"
    uri = f"sqlite:///{database}"
    assert sqlite_path(uri) == database and lock_path(uri) == Path(f"{database}.lock")
    ctx = mp.get_context("spawn")
    barrier, queue = ctx.Barrier(4), ctx.Queue()
    procs = [ctx.Process(target=_start_runs, args=(uri, barrier, 2, queue)) for _ in range(4)]
    for proc in procs:
        proc.start()
    results = [queue.get(timeout=300) for _ in procs]
    for proc in procs:
        proc.join(timeout=60)
    assert results == ["ok"] * 4
    client = MlflowClient(uri)
    experiments = [e for e in client.search_experiments() if e.name == "race"]
    assert len(experiments) == 1
    runs = client.search_runs([experiments[0].experiment_id])
    assert len(runs) == 8 and {r.info.status for r in runs} == {"FINISHED"}


def test_a_sweep_that_cannot_start_stops_before_any_job(tmp_path):
    """Hydra only warns when a callback raises; the sweep callback stops the sweep instead."""
    from scale_helpers import TINY, run_vpcframe

    outputs = tmp_path / "outputs"
    proc = run_vpcframe(["-m", *TINY, "strategy=time,location", "tracking.report_at_end=true",
                         "tracking.report_group_by=[seed]"], outputs, tmp_path / "cache", timeout=300)
    assert proc.returncode != 0
    assert "the sweep cannot start: tracking.report_group_by must be a list of" in proc.stderr
    assert not list(outputs.glob("multiruns/*/*/0"))  # no job started
    assert not (tmp_path / "cache").exists()


def test_sweep_run_names_fit_the_runs_table():
    from vpcframe.tracking.sweep_labels import MAX_TITLE_LENGTH, sweep_title

    assert sweep_title(["seed=0,1"]) == "sweep seed · 2 jobs"
    long = sweep_title(["paths.outputs=/" + "x" * 400, "strategy=" + ",".join("abcdefgh")])
    assert long == "sweep strategy · 8 jobs" and len(long) <= MAX_TITLE_LENGTH
