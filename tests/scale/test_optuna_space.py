"""hydra/sweeper=vpc_optuna's search space (Hydra override syntax -> Optuna distributions) and
its bad-input errors, without running a study; and the sweeper found by Hydra's plugin scan."""

from __future__ import annotations

import pytest
from hydra.errors import CompactHydraException
from hydra_plugins.vpcframe_optuna_sweeper.space import as_override, parse_space
from optuna.distributions import CategoricalDistribution, FloatDistribution, IntDistribution


def test_override_syntax_becomes_optuna_distributions():
    space = parse_space({"strategy.K": "int(interval(10, 200))", "model.lr": "0.1"},
                        ["strategy.K=range(10,200,10)", "model.lr=tag(log, interval(1e-4, 1e-2))",
                         "data.batch_size=choice(16,32)", "strategy=location", "seed=3",
                         "model.momentum=interval(0.5, 0.9)"])
    d = space.distributions
    assert d["strategy.K"] == IntDistribution(10, 190, step=10)  # the command line wins; stop exclusive
    assert d["model.lr"] == FloatDistribution(1e-4, 1e-2, log=True)
    assert d["data.batch_size"] == CategoricalDistribution([16, 32])
    assert d["model.momentum"] == FloatDistribution(0.5, 0.9)
    assert list(space.fixed) == ["strategy=location", "seed=3"]


def test_int_interval_includes_both_ends():
    (dist,) = parse_space(None, ["strategy.K=int(interval(3, 30))"]).distributions.values()
    assert dist == IntDistribution(3, 30)


@pytest.mark.parametrize("arg,needle", [
    ("strategy.K=interval(5, 5)", "strategy.K: expected interval(low, high) with low < high"),
    ("model.lr=tag(log, interval(0, 1))", "model.lr: a log interval needs low > 0"),
    ("strategy.K=range(5, 5)", "strategy.K: the range is empty"),
    ("strategy.K=tag(log, choice(1, 2))", "strategy.K: hydra/sweeper=vpc_optuna samples"),
])
def test_a_search_space_optuna_cannot_sample_fails_in_one_line(arg, needle):
    # Hydra's plugin scan may load the plugin's modules a second time (another class object):
    # caught through Hydra's base class, checked by name.
    with pytest.raises(CompactHydraException) as caught:
        parse_space(None, [arg])
    assert type(caught.value).__name__ == "SearchSpaceError"
    assert str(caught.value).startswith("vpcframe: error: " + needle), str(caught.value)


def test_no_search_space_is_an_error():
    with pytest.raises(CompactHydraException, match="no search space") as caught:
        parse_space(None, ["strategy=location"])
    assert type(caught.value).__name__ == "SearchSpaceError"


def test_trial_values_are_written_back_as_overrides():
    assert as_override("strategy.K", 12) == "strategy.K=12"
    assert as_override("x", True) == "x=true" and as_override("x", None) == "x=null"
    assert as_override("strategy", "location") == "strategy=location"
    assert as_override("note", "a b,c") == "note='a b,c'"


@pytest.mark.parametrize("override,needle", [
    ("hydra.sweeper.pruner.name=sometimes", "hydra.sweeper.pruner.name=sometimes: expected one of"),
    ("hydra.sweeper.storage=sqlite:////tmp/x.db", "needs hydra.sweeper.study_name"),
    ("hydra.sweeper.n_trials=0", "hydra.sweeper.n_trials=0"),
])
def test_bad_sweeper_options_fail_in_one_line_before_any_job(tmp_path, override, needle):
    from scale_helpers import run_vpcframe

    proc = run_vpcframe(["-m", "hydra/sweeper=vpc_optuna", "strategy.K=int(interval(3, 9))",
                         "dataset=synthetic", "dataset.preset=tiny", override],
                        tmp_path / "outputs", tmp_path / "cache", timeout=300)
    assert proc.returncode == 1
    assert "vpcframe: error: " in proc.stderr and needle in proc.stderr, proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "outputs" / "mlflow.db").exists()  # no parent run, no job


def test_a_bad_search_space_on_the_command_line_fails_before_the_parent_run(tmp_path):
    from scale_helpers import run_vpcframe

    proc = run_vpcframe(["-m", "hydra/sweeper=vpc_optuna", "strategy.K=interval(9, 3)",
                         "dataset=synthetic", "dataset.preset=tiny"],
                        tmp_path / "outputs", tmp_path / "cache", timeout=300)
    assert proc.returncode == 1
    assert "vpcframe: error: strategy.K: expected interval(low, high) with low < high" in proc.stderr
    assert not (tmp_path / "outputs" / "mlflow.db").exists()
