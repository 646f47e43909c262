"""The leaderboard machinery end to end on the tiny world: ``experiment=leaderboard`` with 2
strategies x 2 seeds at 20 classes through the real console script (joblib, 2 workers), the
results page it writes at the end, ``vpcframe-results`` rewriting it from the store, and the
rerun of the same command skipping the finished jobs. Slow (4 tiny fine-tunings)."""

from __future__ import annotations

import os
import re
import subprocess

import pytest
from mlflow.tracking import MlflowClient
from report_checks import assert_real_png

from vpcframe.testing import console_script
from vpcframe.tracking import names

VERDICT = r"\*\*(reproduced|not reproduced|reversed)\*\*"


def _sweep(tmp_path, env):
    command = [console_script("vpcframe"), "-m", "experiment=leaderboard", "dataset.preset=tiny",
               "extractor=colorhist", "leaderboard_arm=time,location", "seed=0,1",
               "class_target.n_classes=20", f"paths.outputs={tmp_path}"]
    done = subprocess.run(command, cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=1200)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-5000:]
    return done


def _check_page(text: str) -> None:
    assert "## World `tiny`" in text
    assert "| classes (target) | strategy | seeds | #classes | SR@1 % | SR@5 % | NSR@1 % | loss " \
           "| loc. median m | loc. ≤ 10 m % | place purity % |" in text
    for arm in ("time", "location"):
        assert re.search(rf"^\| 20 \| {arm} \| 2 \| 20\.0 ± 0\.0 \| [\d.]+ ± [\d.]+ \|", text, re.M), arm
    assert re.search(rf"^\| tiny \| 20 \| location beats time \| [-+][\d.]+ \[[-+][\d.]+, "
                     rf"[-+][\d.]+\] \(2 seeds\) \| {VERDICT} \|$", text, re.M), text
    assert "## Discovery rounds vs one round, at equal class counts" in text
    assert re.search(r"\*\*Compute\*\*: the runs took [\d.]+ (min|h) in total", text)
    assert re.search(r"The sweep took [\d.]+ (min|h) wall-clock", text), text
    assert "![SR@5, tiny](RESULTS_tiny.png)" in text


@pytest.mark.slow
@pytest.mark.long
def test_leaderboard_on_the_tiny_world_writes_the_results_page(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}
    env["MPLBACKEND"] = "Agg"
    _sweep(tmp_path, env)

    page = tmp_path / "RESULTS.md"
    _check_page(page.read_text())
    assert_real_png(tmp_path / "RESULTS_tiny.png")

    client = MlflowClient(f"sqlite:///{tmp_path / 'mlflow.db'}")
    experiment = client.get_experiment_by_name("leaderboard")
    runs = client.search_runs([experiment.experiment_id])
    children = [r for r in runs if r.data.tags.get(names.SWEEP_PARENT_TAG) != "true"]
    assert sorted((r.data.params["strategy.name"], r.data.params["seed"]) for r in children) == \
        [("location", "0"), ("location", "1"), ("time", "0"), ("time", "1")]
    for run in children:  # the class count was searched, and what was found is logged
        assert run.data.metrics["partition/n_classes"] == 20
        assert run.data.metrics["partition/class_target_value"] >= 1
        assert run.data.params["class_target.n_classes"] == "20"
    parent = next(r for r in runs if r.data.tags.get(names.SWEEP_PARENT_TAG) == "true")
    logged = {a.path for a in client.list_artifacts(parent.info.run_id, "results")}
    assert {"results/RESULTS.md", "results/RESULTS_tiny.png"} <= logged

    # The command-line tool writes the same page from the store, anywhere.
    out = tmp_path / "docs" / "RESULTS.md"
    done = subprocess.run([console_script("vpcframe-results"), "--tracking-uri",
                           f"sqlite:///{tmp_path / 'mlflow.db'}", "--experiment", "leaderboard",
                           "--out", str(out)], env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    _check_page(out.read_text())
    assert out.read_text().split("## The paper")[1] == page.read_text().split("## The paper")[1]

    # Resumable: the same command again runs no job (all four FINISHED) and rewrites the page.
    page.unlink()
    _sweep(tmp_path, env)
    again = [r for r in client.search_runs([experiment.experiment_id])
             if r.data.tags.get(names.SWEEP_PARENT_TAG) != "true" and r.info.status == "FINISHED"
             and "partition/n_classes" in r.data.metrics]
    assert len(again) == 4
    _check_page(page.read_text())


def test_results_tool_fails_in_one_line_without_a_store(tmp_path):
    done = subprocess.run([console_script("vpcframe-results"), "--tracking-uri",
                           f"sqlite:///{tmp_path / 'none.db'}", "--out", str(tmp_path / "R.md")],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert done.stderr.startswith("vpcframe-results: no MLflow database at ")
    assert done.stderr.count("\n") == 1
    assert not (tmp_path / "R.md").exists()


def _runs(rows):
    import pandas as pd

    return pd.DataFrame([{"world": "w", "target": 50.0, "arm": arm, "seed": float(seed),
                          "sr_top5": sr} for arm, seed, sr in rows])


def test_claims_are_judged_from_the_interval_of_the_paired_difference():
    from vpcframe.report.results_page import claims_table, judge

    # location better by 4..6 points on every seed: CI above 0.
    better = _runs([("time", s, 30 + s) for s in range(3)] + [("location", s, 35 + s + (s % 2))
                                                               for s in range(3)])
    assert judge(better, "location", "time")[0] == "reproduced"
    assert judge(better, "time", "location")[0] == "reversed"
    # differences of both signs: the interval contains 0.
    mixed = _runs([("time", 0, 30), ("time", 1, 30), ("time", 2, 30),
                   ("location", 0, 35), ("location", 1, 25), ("location", 2, 31)])
    verdict, text = judge(mixed, "location", "time")
    assert verdict == "not reproduced" and text.endswith("(3 seeds)")
    table = claims_table(better)
    assert "| w | 50 | location beats time | +5.3 [" in table and "**reproduced**" in table
    # A claim whose arms did not run is left out, not guessed.
    assert "time_appearance" not in table


def test_changed_arms_are_judged_against_the_plain_arm_of_the_same_strategy():
    import pandas as pd

    from vpcframe.report.results_page import arm_changes_table

    def arm(name, strategy, warm, epochs, base):
        return [{"world": "w", "target": 50.0, "strategy": strategy, "rounds": 3, "warm": warm,
                 "epochs": epochs, "arm": name, "seed": float(seed), "sr_top5": base + seed % 2}
                for seed in range(3)]

    runs = pd.DataFrame(arm("la ×3, 1 ep", "la", False, 1, 60) + arm("la ×3 warm, 1 ep", "la", True, 1, 70)
                        + arm("la ×3, 3 ep", "la", False, 3, 55) + arm("ag ×3, 1 ep", "ag", False, 1, 50))
    table = arm_changes_table(runs)
    assert re.search(r"^\| w \| 50 \| la ×3 warm, 1 ep beats la ×3, 1 ep \| \+10\.0 \[\+10\.0, "
                     r"\+10\.0\] \(3 seeds\) \| \*\*reproduced\*\* \|$", table, re.M), table
    assert "| la ×3, 3 ep beats la ×3, 1 ep | -5.0 [-5.0, -5.0] (3 seeds) | **reversed** |" in table
    assert "ag" not in table  # one arm only: nothing to compare
    assert arm_changes_table(runs[runs["strategy"] == "ag"]) == ""


def test_rounds_are_tabulated_from_a_real_stores_metric_histories(tmp_path):
    """Two seeds of a 3-round run and one 1-round run, logged into a real SQLite store: the
    round-by-round table has one row per round with the mean over seeds, and the 1-round run
    is not in it; sweep parents give the wall-clock line."""
    from vpcframe.report.results_page import (
        load_round_history,
        load_runs,
        results_page,
        rounds_claims_table,
        rounds_table,
        sweep_wall_hours,
    )

    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    client = MlflowClient(uri)
    experiment = client.create_experiment("leaderboard")
    for seed, rounds in ((0, 3), (1, 3), (0, 1)):
        run = client.create_run(experiment)
        run_id = run.info.run_id
        for key, value in {"strategy.name": "location_appearance", "discovery.rounds": rounds,
                           "seed": seed, "dataset.preset": "w", "class_target.n_classes": 50,
                           "trainer.max_epochs": 1}.items():
            client.log_param(run_id, key, value)
        for r in range(1, rounds + 1):
            step = 0 if rounds == 1 else r
            client.log_metric(run_id, "test/sr_top5", 0.5 + 0.1 * r + 0.01 * seed, step=step)
            client.log_metric(run_id, "partition/n_classes", 50, step=step)
            client.log_metric(run_id, "partition/place_purity", 0.9 - 0.1 * r, step=step)
            if rounds > 1:
                client.log_metric(run_id, "discovery/feature_place_purity", 0.5, step=r)
            if r > 1:
                client.log_metric(run_id, "discovery/ari_prev", 0.8, step=r)
        client.set_terminated(run_id)
    parent = client.create_run(experiment, tags={names.SWEEP_PARENT_TAG: "true"})
    client.set_terminated(parent.info.run_id, end_time=parent.info.start_time + 1_800_000)

    runs = load_runs(uri, "leaderboard")
    assert sorted(runs["arm"]) == ["location_appearance", "location_appearance ×3",
                                   "location_appearance ×3"]
    history = load_round_history(uri, runs)
    assert sorted(history["round"]) == [1, 1, 2, 2, 3, 3]
    table = rounds_table(history)
    assert re.search(r"^\| w \| 50 \| location_appearance ×3 \| 2 \| 2 \| 70\.5 ± [\d.]+ \| "
                     r"50\.0 ± 0\.0 \| 70\.0 ± 0\.0 \| 50\.0 ± 0\.0 \| 0\.800 ± 0\.000 \|$",
                     table, re.M), table
    assert re.search(r"^\| w \| 50 \| location_appearance ×3 \| 1 \| 2 \| .* \| – \|$", table, re.M)
    assert sweep_wall_hours(uri, "leaderboard") == (pytest.approx(0.5), 1)

    # round 3 against round 1 of the same runs: +0.2 on both seeds, a zero-width interval
    claims = rounds_claims_table(history)
    assert re.search(r"^\| w \| 50 \| location_appearance ×3 \| round 3 beats round 1 \| "
                     r"\+20\.0 \[\+20\.0, \+20\.0\] \(2 seeds\) \| \*\*reproduced\*\* \|$",
                     claims, re.M), claims

    page = results_page(runs, tmp_path / "RESULTS.md", "test", history,
                        sweep_wall_hours(uri, "leaderboard"))
    text = page.read_text()
    assert "### Round by round" in text and "The sweep took 30.0 min wall-clock." in text
    assert "![SR@5 by round, w](RESULTS_rounds_w.png)" in text
    assert_real_png(tmp_path / "RESULTS_rounds_w.png")
    assert "round 3 beats round 1" in text

    # Arms that differ in warm start and epochs are told apart.
    run = client.create_run(experiment)
    for key, value in {"strategy.name": "location_appearance", "discovery.rounds": 3, "seed": 0,
                       "dataset.preset": "w", "class_target.n_classes": 50,
                       "discovery.warm_start": True, "trainer.max_epochs": 3}.items():
        client.log_param(run.info.run_id, key, value)
    client.log_metric(run.info.run_id, "test/sr_top5", 0.5, step=3)
    client.set_terminated(run.info.run_id)
    arms = set(load_runs(uri, "leaderboard")["arm"])
    assert arms == {"location_appearance, 1 ep", "location_appearance ×3, 1 ep",
                    "location_appearance ×3 warm, 3 ep"}, arms
    text = results_page(load_runs(uri, "leaderboard"), tmp_path / "RESULTS.md", "test").read_text()
    assert "### Changed arms against the plain arm" in text
    assert "| w | 50 | location_appearance ×3 warm, 3 ep beats location_appearance ×3, 1 ep | " \
           "-30.0 (1 seed, no interval) | **not reproduced** |" in text, text
