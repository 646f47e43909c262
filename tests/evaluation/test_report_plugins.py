"""The report shows what plugins add: a plugin metric's column (as the plugin declares it) and
the params that tell runs apart; rows never average runs with different params."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from mlflow.entities import Metric, Param
from mlflow.tracking import MlflowClient

from vpcframe.report.build import ReportOptions, build_report
from vpcframe.report.runs import ReportError

TOP3 = '''
from vpcframe.api import Metric, MetricDisplay
class Top3(Metric):
    @classmethod
    def display(cls, key):
        return MetricDisplay("top-3 SR", "share", 2) if key == "sr_top3" else None
    def compute(self, ctx):
        return {"sr_top3": 0.5}
'''


@pytest.fixture
def store(tmp_path, plugin_dist):
    plugin_dist("sr-top3", "0.1", {"vpcframe.metrics": {"sr_top3": "top3_mod:Top3"}},
                {"top3_mod": TOP3})
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    client = MlflowClient(uri)
    exp = client.create_experiment("plugins", artifact_location=str(tmp_path / "artifacts"))
    rng = np.random.default_rng(1)
    for n_headings in (10, 2):  # 10 first: sorted as numbers, "2" < "10"
        for seed in (0, 1):
            run = client.create_run(exp, run_name=f"course_sectors K=10 n_headings={n_headings} seed={seed}")
            params = {"strategy.name": "course_sectors", "strategy.K": "10",
                      "strategy.n_headings": str(n_headings), "seed": str(seed),
                      "extractor.name": "colorhist", "dataset.name": "synthetic",
                      "metrics.sr_top3.name": "sr_top3", "metrics.sr.name": "sr",
                      "metrics.localization.name": "localization",
                      "paths.outputs": f"/tmp/out{seed}", "unknown_metric_plugin": "x"}
            metrics = {"test/sr_top5": rng.uniform(0.2, 0.6), "test/sr_top1": rng.uniform(0, 0.2),
                       "test/sr_top3": 0.01 * n_headings + 0.001 * seed, "test/mystery": 1234.5678,
                       "test/loc_within_2.5m": rng.uniform(0, 1),  # a dotted metric key, not a param
                       "partition/n_classes": 40.0}
            client.log_batch(run.info.run_id, params=[Param(k, v) for k, v in params.items()],
                             metrics=[Metric(k, float(v), 0, 0) for k, v in metrics.items()])
            client.set_terminated(run.info.run_id, "FINISHED")
    return uri


def test_plugin_metric_is_shown_as_declared_and_unknown_metrics_plainly(store, tmp_path):
    report = build_report(ReportOptions(tracking_uri=store, experiment="plugins",
                                        out_dir=tmp_path / "r", plots=False))
    md = (tmp_path / "r" / "report.md").read_text()
    header = next(line for line in md.splitlines() if line.startswith("| Strategy"))
    cells = [c.strip() for c in header.split("|")]
    assert "top-3 SR" in cells and "mystery" in cells and "strategy.n_headings" in cells
    assert all(f"{v:.2f}%" in md for v in (2, 2.1, 10, 10.1))  # share, 2 digits, as declared
    assert "1235" in md  # undeclared: 4 significant digits
    csv = pd.read_csv(tmp_path / "r" / "report.csv")
    assert sorted(csv["sr_top3"]) == pytest.approx([0.02, 0.021, 0.1, 0.101])
    assert "paths.outputs" not in csv.columns  # differs, but does not change results
    assert report.table["strategy.n_headings"].tolist() == ["2", "2", "10", "10"]
    assert "loc. ≤ 2.5 m" in cells


@pytest.mark.parametrize("group_by", [["strategy"], ["strategy.n_headings"]])
def test_group_by_never_averages_runs_with_different_params(store, tmp_path, group_by):
    report = build_report(ReportOptions(tracking_uri=store, experiment="plugins", group_by=group_by,
                                        out_dir=tmp_path / "g", plots=False))
    table = report.table
    assert table["strategy.n_headings"].tolist() == ["2", "10"]
    assert table["n_runs"].tolist() == [2, 2] and table["seeds"].tolist() == ["0,1", "0,1"]
    assert table["sr_top3_mean"].tolist() == pytest.approx([0.0205, 0.1005])
    assert "2.05% ± 0.07%" in report.text


def test_group_by_an_unknown_param_lists_the_varying_ones(store, tmp_path):
    with pytest.raises(ReportError, match=r"--group-by: no run has the param\(s\) \['strategy.n_heading'\]; "
                                          r"params that vary among the runs: strategy.n_headings"):
        build_report(ReportOptions(tracking_uri=store, experiment="plugins",
                                   group_by=["strategy.n_heading"], out_dir=tmp_path, plots=False))


def test_every_builtin_metric_value_declares_its_display():
    from vpcframe.plugins.registry import get_registry
    from vpcframe.testing import make_eval_context

    registry = get_registry(refresh=True)
    ctx = make_eval_context()
    for name in ("sr", "nsr", "loss", "counts", "localization"):
        metric = registry.create("metric", {"name": name})
        for key in metric.compute(ctx):
            display = type(metric).display(key)
            assert display is not None and display.title, (name, key)
    assert registry.load("metric", "sr").display("sr_top3").title == "top-3 SR"
    assert registry.load("metric", "localization").display("loc_top5_within_2.5m").title == \
        "loc. best of 5 ≤ 2.5 m"
