"""Run names tell apart runs that differ in any swept (or, for one run, strategy) parameter."""

from __future__ import annotations

from types import SimpleNamespace

from hydra.types import RunMode
from omegaconf import OmegaConf

from vpcframe.tracking.params import job_run_name, name_keys, run_name, sweep_task_overrides

CONFIG = {"strategy": {"name": "course_sectors", "K": 10, "n_headings": 2}, "seed": 0,
          "extractor": {"name": "colorhist", "image_size": 32}, "model": {"lr": 0.01}}


def test_swept_keys_are_named_others_are_not():
    sweep = ["strategy=course_sectors", "strategy.K=10", "strategy.n_headings=2,4", "seed=0,1",
             "dataset.preset=tiny", "extractor=colorhist,alexnet", "model.lr=0.01,0.1",
             "hydra.launcher.n_jobs=2,3"]
    keys = name_keys([], sweep)
    assert keys == ["strategy.n_headings", "seed", "extractor", "model.lr"]
    assert run_name(CONFIG, keys) == \
        "course_sectors K=10 n_headings=2 extractor=colorhist model.lr=0.01 seed=0"


def test_single_run_names_the_strategy_params_it_set():
    keys = name_keys(["strategy=course_sectors", "strategy.n_headings=2", "dataset.preset=tiny"], None)
    assert keys == ["strategy.n_headings"]
    assert run_name(CONFIG, keys) == "course_sectors K=10 n_headings=2 seed=0"
    assert run_name(CONFIG, []) == "course_sectors K=10 seed=0"


def test_job_run_name_reads_the_sweep_of_its_multirun_folder(tmp_path):
    master = OmegaConf.create({"hydra": {"overrides": {"task": ["strategy.n_headings=2,4", "seed=0"]}}})
    OmegaConf.save(master, tmp_path / "multirun.yaml")
    assert sweep_task_overrides(tmp_path) == ["strategy.n_headings=2,4", "seed=0"]
    job = SimpleNamespace(mode=RunMode.MULTIRUN, sweep=SimpleNamespace(dir=str(tmp_path)),
                          overrides=SimpleNamespace(task=["strategy.n_headings=2", "seed=0"]))
    names = {job_run_name({**CONFIG, "strategy": {**CONFIG["strategy"], "n_headings": n}}, job)
             for n in (2, 4)}
    assert names == {"course_sectors K=10 n_headings=2 seed=0", "course_sectors K=10 n_headings=4 seed=0"}
    assert sweep_task_overrides(tmp_path / "nowhere") is None
