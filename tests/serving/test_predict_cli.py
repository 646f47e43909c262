"""``vpcframe-predict`` on a folder of the run's test images, the ONNX export checked with
onnxruntime, and ``vpcframe-report --recompute`` with a metric plugin installed after the run."""

from __future__ import annotations

import subprocess

import numpy as np
import pandas as pd
import pytest
from mlflow.tracking import MlflowClient
from PIL import Image

from vpcframe.metrics.ranking import top_classes
from vpcframe.serving.topk import top_class_matrix
from vpcframe.testing import console_script

pytestmark = pytest.mark.slow

PREDICT = console_script("vpcframe-predict")


def test_predict_on_the_test_folder_writes_the_runs_top5_and_skips_a_bad_image(tiny_run, tmp_path):
    folder = tmp_path / "test_images"
    (folder / "sub").mkdir(parents=True)
    for i, image in enumerate(tiny_run.test_images):  # lossless, at the run's size
        Image.fromarray(image).save(folder / ("sub" if i % 2 else ".") / f"{i:05d}.png")
    (folder / "broken.png").write_bytes(b"not a png")
    out = tmp_path / "predictions.csv"
    proc = subprocess.run([PREDICT, "--model", str(tiny_run.job_dir), str(folder), "--top-k", "5",
                           "--out", str(out), "--batch-size", "32"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "broken.png" in proc.stderr and "(skipped)" in proc.stderr
    assert "1 bad images skipped" in proc.stdout
    table = pd.read_csv(out)
    index = table["image"].map(lambda p: int(p.rsplit("/", 1)[-1][:-4])).to_numpy()
    assert sorted(index) == list(range(len(tiny_run.test_images)))
    run_rows = pd.read_csv(tiny_run.job_dir / "predictions.csv").set_index("image").loc[index]
    assert (top_class_matrix(table) == top_class_matrix(run_rows)).all()
    assert np.allclose(table[["x", "y"]], run_rows[["x", "y"]])


def test_predict_rejects_a_missing_input_in_one_line(tiny_run, tmp_path):
    proc = subprocess.run([PREDICT, "--model", str(tiny_run.job_dir), str(tmp_path / "nope")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines()[-1].endswith(f"{tmp_path / 'nope'}: no such file or folder")
    proc = subprocess.run([PREDICT, "--model", str(tmp_path), str(tmp_path)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "neither a model folder" in proc.stderr


def test_onnx_export_gives_torchs_top5_on_the_test_session(tiny_run, tmp_path):
    """Tolerance: logits within 1e-4 of the run's (float32 CPU), and identical top-5."""
    import onnxruntime

    out = tmp_path / "model.onnx"
    proc = subprocess.run([PREDICT, "--model", f"runs:/{tiny_run.run_id}/model", "--tracking-uri",
                           tiny_run.uri, "--export", "onnx", "--out", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    session = onnxruntime.InferenceSession(str(out), providers=["CPUExecutionProvider"])
    (logits,) = session.run(["logits"], {"images": tiny_run.test_images})
    assert np.max(np.abs(logits - tiny_run.test_logits)) <= 1e-4
    assert (top_classes(logits, 5) == top_classes(tiny_run.test_logits, 5)).all()


TOP2 = """
from vpcframe.api import Metric, MetricConfig
import numpy as np

class Top2(Metric):
    config_class = MetricConfig
    def compute(self, ctx):
        order = np.argsort(-ctx.logits, axis=1, kind="stable")[:, :2]
        hit = (order == ctx.gt_labels[:, None]).any(axis=1)[ctx.gt_labels >= 0]
        return {"late_top2": float(hit.mean())}
"""


def test_report_recompute_scores_old_runs_with_a_metric_installed_later(tiny_run, plugin_dist,
                                                                        tmp_path, capsys):
    from vpcframe.cli.report_cmd import main as report_main

    plugin_dist("late-metric", "0.1", {"vpcframe.metrics": {"late_top2": "late_mod:Top2"}},
                {"late_mod": TOP2})
    code = report_main(["--tracking-uri", tiny_run.uri, "--recompute", "late_top2,sr",
                        "--no-plots", "--no-log", "--out", str(tmp_path / "report")])
    assert code == 0, capsys.readouterr().err
    metrics = MlflowClient(tiny_run.uri).get_run(tiny_run.run_id).data.metrics
    rows = pd.read_csv(tiny_run.job_dir / "predictions.csv")
    valid = rows["valid"].to_numpy()
    top2 = top_class_matrix(rows)[valid, :2] == rows["true_class"].to_numpy()[valid, None]
    assert metrics["test/late_top2"] == pytest.approx(top2.any(axis=1).mean(), abs=0)
    assert metrics["test/sr_top5"] == tiny_run.metrics["test/sr_top5"]  # recomputed, unchanged
    assert "late_top2" in capsys.readouterr().out  # the report shows the new column
    assert report_main(["--tracking-uri", tiny_run.uri, "--recompute", "no_such_metric"]) == 2
