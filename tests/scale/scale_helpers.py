"""The ``vpcframe`` script in a subprocess, as the scale tests run it (imported by name: a module
called ``conftest`` would be ambiguous with the other test folders' conftest files)."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

from vpcframe.testing import console_script

VPCFRAME = console_script("vpcframe")

#: The cheap job of these tests: tiny world, the colour-histogram extractor, one epoch.
TINY = ["dataset=synthetic", "dataset.preset=tiny", "extractor=colorhist", "trainer.max_epochs=1",
        "plots.enabled=false", "trainer.enable_progress_bar=false", "strategy.K=5"]


def run_vpcframe(args: list[str], outputs: Path, cache: Path, env: dict[str, str] | None = None,
                 tracking_uri: str | None = None, timeout: float = 1500) -> subprocess.CompletedProcess:
    """Run the ``vpcframe`` script from ``outputs.parent`` with outputs and cache set; the
    tracking URI is ``tracking_uri`` (as ``$MLFLOW_TRACKING_URI``) or the default SQLite store
    ``<outputs>/mlflow.db``."""
    env = {k: v for k, v in (env or os.environ).items() if k != "MLFLOW_TRACKING_URI"}
    if tracking_uri:
        env["MLFLOW_TRACKING_URI"] = tracking_uri
    outputs.parent.mkdir(parents=True, exist_ok=True)
    cmd = [VPCFRAME, *args, f"paths.outputs={outputs}", f"paths.cache={cache}"]
    return subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=timeout,
                          cwd=outputs.parent)


def check(proc: subprocess.CompletedProcess) -> subprocess.CompletedProcess:
    assert proc.returncode == 0, proc.stdout[-4000:] + "\n--- stderr ---\n" + proc.stderr[-6000:]
    return proc
