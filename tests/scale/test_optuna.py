"""``experiment=tune_k``: a real Optuna study through hydra-optuna-sweeper, each trial a child
run of the study's parent run, the sweeper fed ``tracking.objective`` (here negated)."""

from __future__ import annotations

import pytest
import yaml
from mlflow_checks import assert_all_finished, only_sweep, sweep_dirs
from scale_helpers import TINY, check, run_vpcframe

pytestmark = pytest.mark.slow

#: The tiny job without its fixed K (the study searches it).
TINY_FREE_K = [arg for arg in TINY if not arg.startswith("strategy.K=")]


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
