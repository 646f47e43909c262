"""``vpcframe new-plugin NAME --kind KIND`` writes a package that installs (pip, into a
folder) and whose own contract tests pass against this vpcframe."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from vpcframe.scaffold.write import new_plugin


def _env(site: Path) -> dict[str, str]:
    path = os.pathsep.join(p for p in (str(site), os.environ.get("PYTHONPATH", "")) if p)
    return {**os.environ, "PYTHONPATH": path, "MPLBACKEND": "Agg"}


def _generate_install_and_test(tmp_path: Path, name: str, kind: str) -> None:
    folder = tmp_path / f"vpcframe-{name.replace('_', '-')}"
    made = subprocess.run([sys.executable, "-m", "vpcframe.cli.app", "new-plugin", name, "--kind", kind,
                           "--out", str(folder)], capture_output=True, text=True, timeout=300)
    assert made.returncode == 0, made.stderr
    assert f"wrote 5 files to {folder}" in made.stdout
    site = tmp_path / "site"
    pip = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                          "--no-build-isolation", "--target", str(site), str(folder)],
                         capture_output=True, text=True, timeout=600)
    assert pip.returncode == 0, pip.stdout + pip.stderr
    assert list(site.glob(f"vpcframe_{name}-0.1.0.dist-info"))
    tests = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests"],
                           cwd=folder, capture_output=True, text=True, timeout=900, env=_env(site))
    assert tests.returncode == 0, tests.stdout[-4000:] + tests.stderr[-2000:]
    assert "2 passed" in tests.stdout
    listed = subprocess.run([sys.executable, "-m", "vpcframe.cli.plugins_cmd", "--kind", kind],
                            capture_output=True, text=True, timeout=300, env=_env(site))
    line = next(line for line in listed.stdout.splitlines() if line.split()[1] == name)
    assert f"vpcframe-{name.replace('_', '-')}==0.1.0" in line and line.rstrip().endswith("ok")


def test_new_strategy_plugin_installs_and_passes_its_tests(tmp_path):
    _generate_install_and_test(tmp_path, "travel_sector", "strategy")


def test_one_package_with_a_strategy_and_a_metric(tmp_path):
    folder = tmp_path / "vpcframe-route-mix"
    made = subprocess.run([sys.executable, "-m", "vpcframe.cli.app", "new-plugin", "route_mix", "--kind",
                           "strategy,metric", "--out", str(folder)], capture_output=True, text=True,
                          timeout=300)
    assert made.returncode == 0, made.stderr
    assert f"wrote 7 files to {folder}" in made.stdout
    sources = {p.name: p.read_text() for p in folder.rglob("*.py")}
    for name, text in sources.items():  # generated code imports only the public API
        imported = {line.split()[1] for line in text.splitlines()
                    if line.startswith(("from vpcframe.", "import vpcframe."))}
        assert imported <= {"vpcframe.api", "vpcframe.testing"}, (name, imported)
    site = tmp_path / "site"
    pip = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                          "--no-build-isolation", "--target", str(site), str(folder)],
                         capture_output=True, text=True, timeout=600)
    assert pip.returncode == 0, pip.stdout + pip.stderr
    tests = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests"],
                           cwd=folder, capture_output=True, text=True, timeout=900, env=_env(site))
    assert tests.returncode == 0 and "4 passed" in tests.stdout, tests.stdout[-4000:]
    listed = subprocess.run([sys.executable, "-m", "vpcframe.cli.plugins_cmd"], capture_output=True,
                            text=True, timeout=300, env=_env(site))
    mine = sorted(line.split()[0] for line in listed.stdout.splitlines()
                  if line.split()[1:3] == ["route_mix", "vpcframe-route-mix==0.1.0"])
    assert mine == ["metric", "strategy"]


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["metric", "extractor", "dataset"])
def test_new_plugin_of_every_other_kind_installs_and_passes_its_tests(tmp_path, kind):
    _generate_install_and_test(tmp_path, f"my_{kind}", kind)


def test_bad_names_and_folders_are_refused(tmp_path):
    with pytest.raises(ValueError, match=r"NAME must be a lower-case Python identifier .*got 'Bad-Name'"):
        new_plugin("Bad-Name", "strategy", tmp_path / "x")
    with pytest.raises(ValueError, match=r"--kind must be one or more of strategy, metric, extractor, "
                                         r"dataset \(comma-separated\), got 'strategy,widget'"):
        new_plugin("ok", "strategy,widget", tmp_path / "x")
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "file").write_text("")
    with pytest.raises(ValueError, match=r"exists and is not empty"):
        new_plugin("ok", "strategy", tmp_path / "full")
