"""What a person reads in the MLflow UI after ``vpcframe -m experiment=paper_table1`` (tiny
world, one seed) that was interrupted after two of its four jobs and run again: a real store,
a real ``mlflow server``, headless Chromium (issue #21).

The screenshots of docs/TRACKING.md are this test's: ``VPCFRAME_SCREENSHOTS=docs/img`` copies
them there (see that page, "Compare in the UI").
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import urllib.parse

import pytest
from browser import Browser, UiServer, chromium_binary, visible_text
from mlflow.tracking import MlflowClient
from PIL import Image
from report_checks import assert_real_png

from vpcframe.testing import console_script
from vpcframe.tracking import names

pytestmark = [pytest.mark.slow, pytest.mark.long]

PAPER = ["time", "location", "time_appearance", "location_appearance"]
TABLE1 = ["-m", "experiment=paper_table1", "dataset.preset=tiny", "extractor=colorhist",
          "trainer.max_epochs=1", "hydra.sweeper.params.seed=0"]


def _vpcframe(args, outputs, cache):
    env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}
    done = subprocess.run([console_script("vpcframe"), *args, f"paths.outputs={outputs}",
                           f"paths.cache={cache}"], cwd=outputs.parent, env={**env, "MPLBACKEND": "Agg"},
                          capture_output=True, text=True, timeout=1500)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-4000:]


@pytest.fixture(scope="module")
def resumed_table1(tmp_path_factory):
    """The store after the interrupted sweep (time and location done) and its rerun."""
    if chromium_binary() is None:
        pytest.skip("needs Chromium (Debian package chromium; .ci/run installs it as root)")
    root = tmp_path_factory.mktemp("table1-ui")
    outputs, cache = root / "outputs", root / "cache"
    _vpcframe([*TABLE1, "strategy=time,location"], outputs, cache)  # "interrupted" half-way
    _vpcframe(TABLE1, outputs, cache)  # the same command again: skips what FINISHED
    uri = f"sqlite:///{outputs / 'mlflow.db'}"
    client = MlflowClient(uri)
    experiment = client.get_experiment_by_name("vpcframe").experiment_id
    (parent,) = client.search_runs([experiment], f"tags.`{names.SWEEP_TAG}` = 'paper_table1 · 4 jobs'"
                                   f" and tags.`{names.SWEEP_PARENT_TAG}` = 'true'")
    with UiServer(uri, root / "server") as server:
        yield server, Browser(root), client, parent.info.run_id, root


def test_the_parent_run_page_shows_table1_with_every_strategy_and_the_headline_metrics(
        resumed_table1):
    server, browser, client, parent_id, root = resumed_table1
    experiment = client.get_run(parent_id).info.experiment_id
    url = f"{server.url}#/experiments/{experiment}/runs/{parent_id}"
    lines = browser.read(url, "Description")
    assert "paper_table1 · 4 jobs" in lines  # the parent's name says what the sweep is
    table = lines[lines.index("Description"):]
    assert "Table 1" in table and any("2 of them from earlier runs" in line for line in table)
    for strategy in PAPER:  # a row per strategy, with its top-5 SR
        row = table.index(strategy)
        assert table[row + 1].isdigit() and table[row + 2].endswith("%"), table[row:row + 4]
    for strategy in PAPER:
        for metric in ("test/sr_top5_mean", "test/sr_top5_n", "partition/n_classes_mean"):
            assert f"{strategy}/{metric}" in lines
    metrics = client.get_run(parent_id).data.metrics
    assert {metrics[f"{s}/test/sr_top5_n"] for s in PAPER} == {1.0}
    shot = browser.screenshot(url, root / "parent_run.png", size="1600,1700")
    _keep(assert_real_png(shot) or shot)


def test_the_compare_view_of_the_sweep_shows_readable_names_and_no_noise(resumed_table1):
    server, browser, client, parent_id, root = resumed_table1
    note = client.get_run(parent_id).data.tags[names.NOTE_TAG]
    (link,) = re.findall(r"\((#/compare-runs[^)]*)\)", note)  # the description links to it
    query = urllib.parse.urlsplit(link[1:]).query
    runs = json.loads(urllib.parse.parse_qs(query)["runs"][0])
    assert len(runs) == 4  # the two reused runs and the two that ran now
    page = browser.read_dom(server.url + link, "Parameters")
    lines = visible_text(page)
    names_ = {client.get_run(run).info.run_name for run in runs}
    assert names_ == {f"{s} K=50 seed=0" for s in PAPER} and names_ <= set(lines)
    plotted = lines[lines.index("Parameters:") + 1: lines.index("Clear All")]
    assert "strategy" in plotted  # the parallel coordinates plot the strategy first, ...
    assert plotted[plotted.index("Metrics:") + 1] == "partition/n_classes"  # ... against #Class
    # The metrics table lists every metric of the runs once, in key order; MLflow renders it as
    # a virtualized grid (45 px rows in a 300 px window), so only its first rows are in the DOM.
    logged = sorted(set().union(*(client.get_run(run).data.metrics for run in runs)))
    table = lines[lines.index("Show diff only", lines.index("Metrics")) + 1:]
    shown = table[:next(i for i, line in enumerate(table) if line not in logged)]
    assert len(shown) >= 10 and shown == logged[:len(shown)], (shown, logged)
    assert "test/loc_median_m" in shown  # the headline metrics come first after partition/*
    heights = re.findall(r"innerScrollContainer[^>]*?height: (\d+)px", page)
    assert str(45 * len(logged)) in heights, (len(logged), heights)  # one row per metric, no more
    assert {"test/loss", "test/sr_top5"} <= set(logged) and "epoch" not in logged
    params_and_metrics = lines[lines.index("Parameters"): lines.index("Artifacts")]
    for noise in ("data/train_camera", "data/test_images", "system/test_n_decoded", "epoch",
                  "paths.outputs", "tracking.uri", "trainer.num_threads"):
        assert noise not in params_and_metrics
    tags = lines[lines.index("Tags"):]
    assert "data/train_camera" in tags and "system/test_n_decoded" in tags  # tags instead
    shot = browser.screenshot(server.url + link, root / "compare_runs.png", size="1600,2000")
    _keep(assert_real_png(shot) or shot)


def test_the_shared_view_groups_the_sweeps_runs_by_strategy(resumed_table1):
    server, browser, client, parent_id, root = resumed_table1
    view = client.get_run(parent_id).data.tags[names.UI_VIEW_TAG]
    lines = browser.read(server.url + view, "Group by: vpcframe.strategy")
    assert {f"Group: {s}" for s in PAPER} <= set(lines)
    assert "test/sr_top5" in lines and lines[lines.index("matching runs") - 1] == "4"
    shot = browser.screenshot(server.url + view, root / "runs_grouped_by_strategy.png",
                              size="1600,800")
    _keep(assert_real_png(shot) or shot)


def _keep(path):
    """Save a screenshot to ``$VPCFRAME_SCREENSHOTS`` (docs/img when making the docs), in 64
    colours: small enough to commit, the text still sharp."""
    folder = os.environ.get("VPCFRAME_SCREENSHOTS")
    if folder:
        os.makedirs(folder, exist_ok=True)
        with Image.open(path) as image:
            image.convert("RGB").quantize(colors=64).save(os.path.join(folder, path.name),
                                                          optimize=True)
