"""Name clashes between real installed distributions (``pip install --target`` + PYTHONPATH, as a
user's venv would have them): every registration listed, one message with the overrides that
pick each side, ``NAME@DIST`` selection, ``VPCFRAME_DISABLE_PLUGINS`` / ``plugins.disable``, a
built-in's name taken by a third party, and the third party's own tests and sweep."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.plugin_sources import pip_install_target, strategy_module, write_source_package
from vpcframe.testing import console_script

#: A third party's strategy that happens to share vpcframe-example's name `course_sectors`.
ACME = "acme-course-sectors"
ACME_STRATEGY = strategy_module(
    "AcmeSectors",
    "return relabel_first_appearance(np.arange(len(poses)) * self.config.n_bins // len(poses))",
    fields="n_bins: int = 7", attributes="plugin_api_version = 1",
    imports="from vpcframe.api import relabel_first_appearance",
    doc="n_bins equal runs of images (the third party's own idea).")
ACME_TESTS = {"test_acme.py": '''
    from acme_sectors import AcmeSectors
    from vpcframe.testing import check_entry_point, check_strategy


    def test_contract():
        assert check_strategy(AcmeSectors, "course_sectors", n_bins=3) > 0


    def test_selectable_by_its_name():
        assert check_entry_point("strategy", "course_sectors") is AcmeSectors
'''}
#: A third party that takes the built-in name `location`.
TAKER = "acme-location"


@pytest.fixture(scope="module")
def sites(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("clash")
    acme = write_source_package(root / "src-acme", ACME,
                                {"vpcframe.strategies": {"course_sectors": "acme_sectors:AcmeSectors"}},
                                {"acme_sectors": ACME_STRATEGY}, tests=ACME_TESTS)
    taker = write_source_package(root / "src-taker", TAKER,
                                 {"vpcframe.strategies": {"location": "acme_location:AcmeSectors"}},
                                 {"acme_location": ACME_STRATEGY})
    for folder, site in ((acme, root / "site-acme"), (taker, root / "site-taker")):
        pip_install_target(folder, site)
    return {"acme": root / "site-acme", "taker": root / "site-taker", "acme_src": acme}


def run(args: list[str], site: Path, cwd: Path | None = None, **env: str) -> subprocess.CompletedProcess:
    """``args`` with ``site`` on PYTHONPATH, ``env`` added; no switches or store inherited."""
    environment = {k: v for k, v in os.environ.items()
                   if k not in ("VPCFRAME_DISABLE_PLUGINS", "MLFLOW_TRACKING_URI")}
    environment.update({"PYTHONPATH": str(site), "MPLBACKEND": "Agg", **env})
    return subprocess.run(args, capture_output=True, text=True, env=environment, cwd=cwd, timeout=900)


def test_every_registration_is_listed_and_the_clash_explained_once(sites):
    done = run([console_script("vpcframe-plugins"), "--kind", "strategy"], sites["acme"])
    assert done.returncode == 0, done.stderr
    lines = [line.split(None, 3) for line in done.stdout.splitlines() if line.startswith("strategy")]
    sides = {dist: status for kind, name, dist, status in lines if name == "course_sectors"}
    assert set(sides) == {f"{ACME}==1.0", "vpcframe-example==0.1.0"}
    assert sides[f"{ACME}==1.0"] == f"ok; name clash: select with strategy=course_sectors@{ACME}"
    assert done.stdout.count("is registered by 2 distributions") == 1
    message = next(line for line in done.stdout.splitlines() if "registered by 2" in line)
    for override in (f"strategy=course_sectors@{ACME}", "strategy=course_sectors@vpcframe-example",
                     f"VPCFRAME_DISABLE_PLUGINS={ACME}", "VPCFRAME_DISABLE_PLUGINS=vpcframe-example"):
        assert override in message


def test_the_plain_name_fails_once_and_each_side_is_selectable(sites):
    vpcframe = console_script("vpcframe")
    done = run([vpcframe, "strategy=course_sectors", "--cfg", "job"], sites["acme"])
    assert done.returncode == 1
    assert done.stderr.count("registered by 2 distributions") == 1, done.stderr
    assert done.stderr.startswith("vpcframe: error: strategy plugin name 'course_sectors'")
    assert f"strategy=course_sectors@{ACME} or strategy=course_sectors@vpcframe-example" in done.stderr
    acme = run([vpcframe, f"strategy=course_sectors@{ACME}", "strategy.n_bins=3", "--cfg", "job"],
               sites["acme"])
    assert acme.returncode == 0, acme.stderr
    assert f"name: course_sectors@{ACME}\n  n_bins: 3\n" in acme.stdout
    ours = run([vpcframe, "strategy=course_sectors@vpcframe_Example", "--cfg", "job"], sites["acme"])
    assert ours.returncode == 0, ours.stderr
    assert "name: course_sectors@vpcframe_Example\n  K: 10\n  n_headings: 4\n" in ours.stdout


@pytest.mark.parametrize("how", ["env", "override"])
def test_a_switched_off_distribution_leaves_the_other_side(sites, how):
    env = {"VPCFRAME_DISABLE_PLUGINS": "vpcframe-example"} if how == "env" else {}
    extra = [] if how == "env" else ["plugins.disable=[vpcframe_example]"]
    done = run([console_script("vpcframe"), "strategy=course_sectors", *extra, "--cfg", "job"],
               sites["acme"], **env)
    assert done.returncode == 0, done.stderr
    assert "name: course_sectors\n  n_bins: 7\n" in done.stdout
    if how == "env":
        listed = run([console_script("vpcframe-plugins")], sites["acme"], **env)
        assert "registered by 2" not in listed.stdout
        example = [line for line in listed.stdout.splitlines() if "vpcframe-example" in line]
        assert len(example) == 3 and all(line.endswith("disabled (VPCFRAME_DISABLE_PLUGINS / "
                                                       "plugins.disable)") for line in example)


def test_a_builtin_name_taken_by_a_third_party_is_a_clash(sites):
    vpcframe = console_script("vpcframe")
    default = run([vpcframe, "--cfg", "job"], sites["taker"])  # the default strategy is location
    assert default.returncode == 1
    assert "strategy plugin name 'location' is registered by 2 distributions" in default.stderr
    assert "strategy=location@vpcframe" in default.stderr and f"strategy=location@{TAKER}" in default.stderr
    builtin = run([vpcframe, "strategy=location@vpcframe", "--cfg", "job"], sites["taker"])
    assert builtin.returncode == 0 and "name: location@vpcframe\n  K: 50\n" in builtin.stdout
    off = run([vpcframe, "--cfg", "job"], sites["taker"], VPCFRAME_DISABLE_PLUGINS=TAKER)
    assert off.returncode == 0 and "name: location\n  K: 50\n" in off.stdout


@pytest.mark.long
def test_the_third_partys_own_tests_pass_and_its_sweep_reports(sites, tmp_path):
    pytest_cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests"]
    clashing = run(pytest_cmd, sites["acme"], cwd=sites["acme_src"])
    assert clashing.returncode == 1 and "cannot be selected" in clashing.stdout  # not silent
    own = run(pytest_cmd, sites["acme"], cwd=sites["acme_src"],
              VPCFRAME_DISABLE_PLUGINS="vpcframe-example")
    assert own.returncode == 0 and "2 passed" in own.stdout, own.stdout[-3000:]

    sweep = run([console_script("vpcframe"), "-m", "strategy=course_sectors", "strategy.n_bins=2,3",
                 "dataset.preset=tiny", "extractor=colorhist", "trainer.max_epochs=1",
                 "metrics=[sr,loss]", "plots.enabled=false", "trainer.enable_progress_bar=false",
                 f"paths.outputs={tmp_path / 'out'}"], sites["acme"], cwd=tmp_path,
                VPCFRAME_DISABLE_PLUGINS="vpcframe-example")
    assert sweep.returncode == 0, sweep.stderr[-4000:]
    report = run([console_script("vpcframe-report"), f"paths.outputs={tmp_path / 'out'}",
                  "--group-by", "strategy", "--no-plots"], sites["acme"], cwd=tmp_path)
    assert report.returncode == 0, report.stderr
    text = (tmp_path / "out" / "report" / "vpcframe" / "report.md").read_text()
    rows = [line for line in text.splitlines() if line.startswith("| course_sectors")]
    assert len(rows) == 2  # n_bins 2 and 3, never averaged together
