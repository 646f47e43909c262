"""The configs ship inside the wheel: a non-editable install composes the same config."""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from omegaconf import OmegaConf

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def unpacked_wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(REPO), "--no-deps",
                    "--no-build-isolation", "-q", "-w", str(out)], check=True, timeout=300,
                   capture_output=True)
    wheels = list(out.glob("vpcframe-*.whl"))
    assert len(wheels) == 1
    target = out / "site"
    with zipfile.ZipFile(wheels[0]) as zf:
        zf.extractall(target)
    return target


def test_wheel_contains_every_config_file(unpacked_wheel):
    shipped = {p.relative_to(unpacked_wheel / "vpcframe" / "conf").as_posix()
               for p in (unpacked_wheel / "vpcframe" / "conf").rglob("*.yaml")}
    in_repo = {p.relative_to(REPO / "conf").as_posix() for p in (REPO / "conf").rglob("*.yaml")}
    assert shipped == in_repo and "config.yaml" in shipped
    entry_points = next(unpacked_wheel.glob("vpcframe-*.dist-info")) / "entry_points.txt"
    assert "vpcframe.strategies" in entry_points.read_text()


def test_non_editable_install_composes_the_config(unpacked_wheel, tmp_path):
    env = {**os.environ, "PYTHONPATH": str(unpacked_wheel)}
    code = ("import vpcframe, sys; print(vpcframe.__file__, file=sys.stderr); "
            "sys.argv=['vpcframe','--cfg','job']; from vpcframe.cli.app import main; main()")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         cwd=tmp_path, timeout=300)
    assert out.returncode == 0, out.stderr
    assert str(unpacked_wheel) in out.stderr  # the wheel's copy was imported, not the source tree
    cfg = OmegaConf.create(out.stdout)
    assert cfg.strategy.name == "location" and cfg.dataset.name == "synthetic"
