"""The quick commands (`vpcframe --cfg job`, `vpcframe --help`, `vpcframe-plugins`) import no heavy
library: every plugin module is imported by them, so each must import torch, Lightning, MLflow,
scikit-learn, SciPy and pandas only inside the functions that use them."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
HEAVY = ("torch", "pytorch_lightning", "lightning", "mlflow", "sklearn", "scipy", "pandas")

# Runs a console-script entry point as the installed script would, then (at exit, after Hydra
# or argparse called sys.exit) writes the top-level names of every imported module to a file.
WRAPPER = """
import atexit, importlib, json, sys
out, target = sys.argv[1], sys.argv[2]
def dump():
    with open(out, "w") as f:
        json.dump(sorted({m.split(".")[0] for m in list(sys.modules)}), f)
atexit.register(dump)
module, func = target.split(":")
sys.argv = [module] + sys.argv[3:]
sys.exit(getattr(importlib.import_module(module), func)())
"""


def _imported(tmp_path: Path, target: str, *args: str) -> tuple[subprocess.CompletedProcess, set[str]]:
    out = tmp_path / "modules.json"
    env = dict(os.environ)
    # This checkout's package and example plugin, ahead of whatever the venv's editable installs
    # point at.
    paths = [str(REPO), str(REPO / "plugins" / "vpcframe-xy-kmeans" / "src")]
    env["PYTHONPATH"] = os.pathsep.join(paths + [env.get("PYTHONPATH", "")])
    proc = subprocess.run([sys.executable, "-c", WRAPPER, str(out), target, *args],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert out.exists(), f"the command did not get to exit normally:\n{proc.stderr[-2000:]}"
    return proc, set(json.loads(out.read_text()))


@pytest.mark.parametrize("target,args", [
    ("vpcframe.cli.app:main", ("--cfg", "job")),
    ("vpcframe.cli.app:main", ("--help",)),
    ("vpcframe.cli.plugins_cmd:main", ()),
], ids=["cfg-job", "help", "plugins"])
def test_quick_commands_import_no_heavy_library(tmp_path, target, args):
    proc, modules = _imported(tmp_path, target, *args)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip(), "the command printed nothing"
    heavy = sorted(m for m in HEAVY if m in modules)
    assert not heavy, f"{target} {' '.join(args)} imported {heavy}"


def test_cfg_job_still_composes_every_plugin_config(tmp_path):
    """Lazy imports must not cost the config: plugin keys are still there and type-checked."""
    proc, _ = _imported(tmp_path, "vpcframe.cli.app:main", "--cfg", "job",
                        "extractor=resnet18", "strategy=time_appearance", "strategy.K=7")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "name: resnet18" in proc.stdout and "K: 7" in proc.stdout
    proc, _ = _imported(tmp_path, "vpcframe.cli.app:main", "--cfg", "job", "extractor.image_size=big")
    assert proc.returncode != 0 and "image_size" in proc.stderr


def test_plugin_modules_import_without_torch(tmp_path):
    """Every built-in plugin module (and its config dataclass) imports with torch blocked."""
    code = """
import importlib.abc, sys
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name.split(".")[0] in %r:
            raise ImportError("blocked: " + name)
sys.meta_path.insert(0, Block())
import importlib.metadata as md
for group in ("vpcframe.datasets", "vpcframe.strategies", "vpcframe.extractors", "vpcframe.metrics"):
    for ep in md.entry_points(group=group):
        cls = ep.load()
        cls.config_class(name=ep.name)
print("ok")
""" % (HEAVY,)
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), str(REPO / "plugins" / "vpcframe-xy-kmeans" / "src"),
                                         env.get("PYTHONPATH", "")])
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stderr[-3000:]
