"""``hydra/sweeper=vpc_optuna`` (plugins/vpcframe-optuna-sweeper) with real processes: the
``experiment=tune_k`` study, a persistent study stopped by SIGTERM and resumed, two sweeper
processes sharing one SQLite study, a pruned trial, trials in flight through joblib."""

from __future__ import annotations

import signal
import time

import pytest
import yaml
from mlflow_checks import assert_all_finished, only_sweep, sweep_dirs, sweeps
from scale_helpers import TINY, check, run_vpcframe, start_vpcframe

pytestmark = pytest.mark.slow

#: The tiny job without its fixed K (the study searches it).
TINY_FREE_K = [arg for arg in TINY if not arg.startswith("strategy.K=")]
#: A study over K of the location strategy.
OVER_K = ["-m", "hydra/sweeper=vpc_optuna", *TINY_FREE_K, "strategy=location",
          "strategy.K=int(interval(3, 12))", "hydra.sweeper.sampler.seed=0"]


def _study(url: str, name: str):
    import optuna

    return optuna.load_study(study_name=name, storage=url)


def _states(study) -> dict[int, str]:
    return {t.number: t.state.name for t in study.get_trials(deepcopy=False)}


def test_optuna_study_over_k_with_each_trial_a_child_run(tmp_path, shared_cache):
    outputs = tmp_path / "outputs"
    args = ["-m", "experiment=tune_k", *TINY_FREE_K, "hydra.sweeper.n_trials=3",
            "strategy.K=int(interval(3, 30))",  # a command-line search space wins over the preset's
            "tracking.objective=-test/loc_median_m"]
    proc = check(run_vpcframe(args, outputs, shared_cache))
    sweep = only_sweep(f"sqlite:///{outputs}/mlflow.db")
    assert_all_finished(sweep, 3)
    trials = [(int(r.data.params["strategy.K"]), int(r.data.params["strategy.n_appearance"]))
              for r in sweep.children]
    assert all(3 <= k <= 30 and 2 <= n <= 16 for k, n in trials), trials
    assert len(set(trials)) > 1, trials  # the sampler moved
    assert all(r.data.params["strategy.name"] == "location_appearance" for r in sweep.children)
    # the sweeper maximised what the app returned: minus the localization median
    (sweep_dir,) = sweep_dirs(outputs)
    results = yaml.safe_load((sweep_dir / "optimization_results.yaml").read_text())
    best = max(sweep.children, key=lambda r: -r.data.metrics["test/loc_median_m"])
    assert results["best_value"] == pytest.approx(-best.data.metrics["test/loc_median_m"])
    assert results["best_params"]["strategy.K"] == int(best.data.params["strategy.K"])
    assert proc.stdout.count("objective -test/loc_median_m = ") + proc.stderr.count(
        "objective -test/loc_median_m = ") >= 3
    # the study's plots are on the parent run
    artifacts = {a.path for a in sweep.client.list_artifacts(sweep.parent.info.run_id, "optuna")}
    assert {"optuna/optimization_history.png", "optuna/param_importances.png",
            "optuna/optimization_results.yaml"} <= artifacts, artifacts


def test_a_persistent_study_stopped_by_sigterm_resumes_with_every_trial_once(tmp_path, shared_cache):
    outputs = tmp_path / "outputs"
    url = f"sqlite:///{tmp_path / 'optuna.db'}"
    args = [*OVER_K, f"hydra.sweeper.storage={url}", "hydra.sweeper.study_name=resume",
            "hydra.sweeper.n_trials=3"]
    first = start_vpcframe(args, outputs, shared_cache, name="first")
    first.wait_for(r"trial 1: strategy\.K=")
    # Inside trial 1's fit: its stage line "fine-tune" is the next one printed (a fixed sleep
    # outlasted a whole tiny trial on an idle machine).
    fits = (first.stdout + first.stderr).count("fine-tune")
    deadline = time.monotonic() + 300
    while (first.stdout + first.stderr).count("fine-tune") <= fits and time.monotonic() < deadline:
        time.sleep(0.05)
    first.proc.send_signal(signal.SIGTERM)
    assert first.finish(timeout=300) == 143, first.stderr[-3000:]
    states = _states(_study(url, "resume"))
    assert states == {0: "COMPLETE", 1: "FAIL"}, states

    check(run_vpcframe(args, outputs, shared_cache))  # the same command again
    study = _study(url, "resume")
    states = _states(study)
    assert [n for n, s in states.items() if s == "COMPLETE"] == [0, 2, 3], states
    assert study.trials[1].user_attrs.get("vpcframe.interrupted") == "JobInterrupted"
    # MLflow: trial 0 ran once (first sweep), trial 1 KILLED there, trials 2 and 3 in the second
    first_sweep, second_sweep = sweeps(f"sqlite:///{outputs}/mlflow.db")
    assert first_sweep.parent.info.status == "KILLED"
    assert sorted(r.info.status for r in first_sweep.children) == ["FINISHED", "KILLED"]
    assert_all_finished(second_sweep, 2)
    first_dir, second_dir = sweep_dirs(outputs)
    assert sorted(p.name for p in second_dir.iterdir() if p.name.isdigit()) == ["2", "3"]
    finished = [int(r.data.params["strategy.K"]) for s in (first_sweep, second_sweep)
                for r in s.children if r.info.status == "FINISHED"]
    assert finished == [int(t.params["strategy.K"]) for t in study.trials if t.state.name == "COMPLETE"]


def test_two_sweeper_processes_share_one_sqlite_study(tmp_path, shared_cache):
    url = f"sqlite:///{tmp_path / 'optuna.db'}"
    args = [*OVER_K, f"hydra.sweeper.storage={url}", "hydra.sweeper.study_name=shared",
            "hydra.sweeper.n_trials=4"]
    a = start_vpcframe(args, tmp_path / "a", shared_cache, name="a")
    b = start_vpcframe(args, tmp_path / "b", shared_cache, name="b")
    assert a.finish() == 0, a.stderr[-3000:]
    assert b.finish() == 0, b.stderr[-3000:]
    study = _study(url, "shared")
    complete = [t.number for t in study.trials if t.state.name == "COMPLETE"]
    assert len(complete) == 4, _states(study)
    # each process ran trials of the one study, none twice
    ran = {name: sorted(int(p.name) for d in sweep_dirs(tmp_path / name) for p in d.iterdir()
                        if p.name.isdigit()) for name in ("a", "b")}
    assert ran["a"] and ran["b"], ran
    assert sorted(ran["a"] + ran["b"]) == complete, (ran, _states(study))


def test_a_pruned_trial_is_pruned_in_optuna_and_tagged_in_mlflow(tmp_path, shared_cache):
    outputs = tmp_path / "outputs"
    # ThresholdPruner(lower=0) on -val/loss (always < 0): pruned at the first validation
    args = [*OVER_K, "hydra.sweeper.n_trials=1", "trainer.max_epochs=3",
            "hydra.sweeper.pruner.name=threshold", "+hydra.sweeper.pruner.args.lower=0.0"]
    proc = check(run_vpcframe(args, outputs, shared_cache))
    (sweep_dir,) = sweep_dirs(outputs)
    import optuna

    (trial,) = optuna.load_study(study_name="vpc_optuna",
                                 storage=f"sqlite:///{sweep_dir / 'optuna.db'}").trials
    assert trial.state.name == "PRUNED" and trial.user_attrs["vpcframe.pruned_epoch"] == 0
    assert list(trial.intermediate_values) == [0]
    sweep = only_sweep(f"sqlite:///{outputs}/mlflow.db")
    (run,) = sweep.children
    assert run.info.status == "FINISHED"
    assert run.data.tags["vpcframe.pruned"] == "true" and run.data.tags["vpcframe.pruned_epoch"] == "0"
    history = sweep.client.get_metric_history(run.info.run_id, "val/loss")
    assert len(history) == 1, history  # stopped after the first of 3 epochs
    assert "pruned at epoch 0" in proc.stdout + proc.stderr


def test_a_new_trial_starts_as_soon_as_one_ends_not_per_batch(tmp_path, shared_cache):
    """Two trials in flight through joblib, trial 0 made 45 s slower (pause_callback.SlowJob):
    trial 2 is asked as soon as trial 1 ends, while trial 0, the slowest of the first two, still
    runs (a per-batch sweeper would wait for it). Read back from the study's and MLflow's times."""
    import os
    from pathlib import Path

    outputs = tmp_path / "outputs"
    env = {**os.environ, "SLOW_JOB_0": "45", "PYTHONPATH": os.pathsep.join(
        filter(None, [str(Path(__file__).parent), os.environ.get("PYTHONPATH")]))}
    args = [*OVER_K, "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", "hydra.sweeper.n_jobs=2",
            "hydra.sweeper.n_trials=3", "trainer.num_threads=1",
            "+hydra.callbacks.slow._target_=pause_callback.SlowJob"]
    check(run_vpcframe(args, outputs, shared_cache, env=env))
    sweep = only_sweep(f"sqlite:///{outputs}/mlflow.db")
    assert_all_finished(sweep, 3)
    (sweep_dir,) = sweep_dirs(outputs)
    t0, t1, t2 = _study(f"sqlite:///{sweep_dir / 'optuna.db'}", "vpc_optuna").trials
    assert t1.datetime_start < t0.datetime_complete  # 0 and 1 in flight together
    assert t1.datetime_complete < t0.datetime_complete  # the fast one ended first
    assert t1.datetime_complete <= t2.datetime_start < t0.datetime_complete  # n_jobs kept, no batch
    runs = {Path(r.data.tags["vpcframe.output_dir"]).name: r.info for r in sweep.children}
    assert runs["1"].end_time <= runs["2"].start_time < runs["0"].end_time
