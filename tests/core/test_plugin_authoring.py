"""Authoring: in-process registration (``vpcframe.api.register``), the entry-point check of the
kit, deprecation warnings on old internal modules, and the metric direction that
``tracking.objective`` reads."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from dataclasses import dataclass

import numpy as np
import pytest

from tests.plugin_sources import strategy_module
from vpcframe.api import MetricDisplay, Strategy, StrategyConfig, register
from vpcframe.config.objective import parse_objective
from vpcframe.plugins import in_process
from vpcframe.plugins.registry import PluginClashError, get_registry
from vpcframe.testing import check_entry_point, create_plugin


@dataclass
class TryConfig(StrategyConfig):
    K: int = 2


class TryStrategy(Strategy):
    config_class = TryConfig

    def partition(self, poses, features, seed):
        return (np.arange(len(poses)) % self.config.K).astype(np.int64)


@pytest.fixture
def forget():
    names: list[tuple[str, str]] = []
    yield names.append
    for kind, name in names:
        in_process.unregister(kind, name)


def test_register_as_call_and_decorator_is_seen_at_once(forget):
    forget(("strategy", "my_try"))
    assert register("strategy", "my_try", TryStrategy) is TryStrategy
    assert "my_try" in get_registry().names("strategy")
    assert create_plugin("strategy", "my_try", K=3).config.K == 3
    info = get_registry().info("strategy", "my_try")
    assert (info.distribution, info.value) == ("in-process", f"{__name__}:TryStrategy")

    forget(("strategy", "my_try2"))

    @register("strategy", "my_try2")
    class Again(TryStrategy):
        pass

    assert get_registry().load("strategy", "my_try2") is Again
    register("strategy", "my_try2", TryStrategy)  # a re-run notebook cell replaces it
    assert get_registry().load("strategy", "my_try2") is TryStrategy


def test_register_checks_the_class_now(forget):
    with pytest.raises(ValueError, match="register: unknown plugin kind 'widget'; kinds: dataset"):
        register("widget", "x", TryStrategy)
    with pytest.raises(ValueError, match="lower-case identifier .*got 'My-Try'"):
        register("strategy", "My-Try", TryStrategy)
    with pytest.raises(TypeError, match="is not a subclass of vpcframe.plugins.contracts.Metric"):
        register("metric", "not_a_metric", TryStrategy)


def test_an_in_process_name_that_is_installed_too_is_a_clash(forget):
    forget(("strategy", "location"))
    register("strategy", "location", TryStrategy)
    with pytest.raises(PluginClashError, match="strategy=location@in-process or strategy=location@vpcframe|"
                                               "strategy=location@vpcframe or strategy=location@in-process"):
        get_registry().load("strategy", "location")
    assert get_registry().load("strategy", "location@in-process") is TryStrategy


def test_a_run_started_from_the_process_sees_an_in_process_plugin(tmp_path):
    script = tmp_path / "notebook.py"
    script.write_text(textwrap.dedent('''
        import sys
        import numpy as np
        from vpcframe.api import Strategy, StrategyConfig, register

        @register("strategy", "notebook_try")
        class NotebookTry(Strategy):
            config_class = StrategyConfig
            def partition(self, poses, features, seed):
                return np.zeros(len(poses), np.int64)

        from vpcframe.cli.app import main
        sys.argv = ["vpcframe", "strategy=notebook_try", "--cfg", "job"]
        main()
    '''))
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=600,
                          env={**os.environ, "MPLBACKEND": "Agg"})
    assert done.returncode == 0, done.stderr
    assert "strategy:\n  name: notebook_try\n" in done.stdout
    fresh = subprocess.run([sys.executable, "-m", "vpcframe.cli.app", "strategy=notebook_try", "--cfg",
                            "job"], capture_output=True, text=True, timeout=600)
    assert fresh.returncode == 1 and "unknown strategy plugin 'notebook_try'" in fresh.stderr


def test_check_entry_point_loads_by_name_as_a_run_would(plugin_dist):
    undeclared = strategy_module("Plain", "return np.zeros(len(poses), np.int64)")
    declared = strategy_module("Declared", "return np.zeros(len(poses), np.int64)",
                               attributes="plugin_api_version = 1")
    plugin_dist("entry-dist", "0.2", {"vpcframe.strategies": {"plain_one": "plain_mod:Plain",
                                                              "declared_one": "declared_mod:Declared"}},
                {"plain_mod": undeclared, "declared_mod": declared})
    import declared_mod

    assert check_entry_point("strategy", "declared_one") is declared_mod.Declared
    with pytest.raises(AssertionError, match=r"strategy plugin 'plain_one' \(entry-dist==0.2, "
                                             r"plain_mod.Plain\) declares plugin_api_version=None; set "
                                             r"plugin_api_version"):
        check_entry_point("strategy", "plain_one")
    with pytest.raises(AssertionError, match=r"strategy plugin 'declard_one' cannot be selected: unknown "
                                             r"strategy plugin 'declard_one'.*did you mean 'declared_one'"):
        check_entry_point("strategy", "declard_one")


@pytest.mark.parametrize("old, public", [("vpcframe.testing.checks", "vpcframe.testing"),
                                         ("vpcframe.testing.config_check", "vpcframe.testing"),
                                         ("vpcframe.config.check", "vpcframe.config.plugin_overrides")])
def test_old_internal_modules_warn_with_the_public_replacement(old, public):
    strict = subprocess.run([sys.executable, "-W", "error::DeprecationWarning", "-c", f"import {old}"],
                            capture_output=True, text=True, timeout=300)
    assert strict.returncode == 1
    assert f"{old} is an internal module that moved to" in strict.stderr
    assert f"import from {public} instead" in strict.stderr
    works = subprocess.run([sys.executable, "-W", "ignore::DeprecationWarning", "-c",
                            f"import {old} as m; print(m.__name__)"], capture_output=True, text=True,
                           timeout=300)
    assert works.returncode == 0 and works.stdout.strip() != old  # the moved module itself


def test_get_registry_warns_a_caller_outside_vpcframe():
    code = compile("get_registry()", "/elsewhere/old_plugin/tests/test_old.py", "exec")
    with pytest.warns(DeprecationWarning, match=r"get_registry is internal; use "
                                                r"vpcframe.testing.check_entry_point"):
        exec(code, {"get_registry": get_registry})


def test_the_objective_follows_the_declared_direction():
    metrics = {"sr": {"name": "sr"}, "loss": {"name": "loss"}, "localization": {"name": "localization"}}
    logged = {"test/loss": 2.5, "test/sr_top5": 0.4, "test/loc_median_m": 12.0, "partition/n_classes": 9}
    assert parse_objective("test/loss", metrics).value(logged) == -2.5  # lower is better: negated
    assert parse_objective("-test/loss", metrics).value(logged) == -2.5  # the explicit '-' still works
    assert parse_objective("test/loc_median_m", metrics).value(logged) == -12.0
    assert parse_objective("-test/loc_median_m").value(logged) == -12.0
    assert parse_objective("test/sr_top5", metrics).value(logged) == 0.4
    assert parse_objective("partition/n_classes", metrics).value(logged) == 9
    assert parse_objective("test/loss", ["sr"]).value(logged) == 2.5  # loss plugin not selected
    assert "lower is better" in parse_objective("test/loss", metrics).text
    with pytest.raises(ValueError, match="MetricDisplay.better must be 'higher', 'lower' or '', got 'down'"):
        MetricDisplay("x", better="down")


@pytest.mark.long
def test_a_real_run_from_the_process_uses_the_in_process_strategy(tmp_path):
    script = tmp_path / "notebook_run.py"
    script.write_text(textwrap.dedent(f'''
        import sys
        import numpy as np
        from vpcframe.api import Strategy, StrategyConfig, register

        @register("strategy", "notebook_run")
        class NotebookRun(Strategy):
            config_class = StrategyConfig
            def partition(self, poses, features, seed):
                return (np.arange(len(poses)) * 3 // len(poses)).astype(np.int64)

        from vpcframe.cli.app import main
        sys.argv = ["vpcframe", "strategy=notebook_run", "dataset.preset=tiny", "extractor=colorhist",
                    "trainer.max_epochs=1", "plots.enabled=false", "metrics=[sr]",
                    "paths.outputs={tmp_path / 'out'}"]
        main()
    '''))
    env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=900,
                          env={**env, "MPLBACKEND": "Agg"}, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-4000:]
    from mlflow.tracking import MlflowClient

    client = MlflowClient(f"sqlite:///{tmp_path / 'out' / 'mlflow.db'}")
    [run] = client.search_runs([client.get_experiment_by_name("vpcframe").experiment_id])
    assert run.data.params["strategy.name"] == "notebook_run"
    assert run.data.metrics["partition/n_classes"] == 3
