"""The ``vpcframe`` script in a subprocess, as the scale tests run it (imported by name: a module
called ``conftest`` would be ambiguous with the other test folders' conftest files)."""

from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

from vpcframe.testing import console_script
from vpcframe.testing.console import wait_until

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


class Started:
    """A ``vpcframe`` process started in the background (:func:`start_vpcframe`)."""

    def __init__(self, proc: subprocess.Popen, out: Path, err: Path) -> None:
        self.proc, self._out, self._err = proc, out, err

    @property
    def stdout(self) -> str:
        return self._out.read_text(errors="replace")

    @property
    def stderr(self) -> str:
        return self._err.read_text(errors="replace")

    def wait_for(self, pattern: str, timeout: float = 600.0) -> None:
        """Block until the regex ``pattern`` appears in stdout or stderr."""
        rx = re.compile(pattern, flags=re.M)
        wait_until(lambda: bool(rx.search(self.stdout) or rx.search(self.stderr)), timeout,
                   repr(pattern), self.proc, details=self.tails)

    def wait_until(self, predicate, what: str, timeout: float = 600.0) -> None:
        """Block until ``predicate()``; fails if the process ends first."""
        wait_until(predicate, timeout, what, self.proc, details=self.tails)

    def tails(self) -> str:
        return f"{self.stdout[-3000:]}\n--- stderr ---\n{self.stderr[-3000:]}"

    def finish(self, timeout: float = 900.0) -> int:
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            raise


def start_vpcframe(args: list[str], outputs: Path, cache: Path, name: str = "run",
                   env: dict[str, str] | None = None) -> Started:
    """:func:`run_vpcframe` in the background; stdout / stderr in ``outputs.parent/<name>.*``."""
    env = {k: v for k, v in (env or os.environ).items() if k != "MLFLOW_TRACKING_URI"}
    outputs.mkdir(parents=True, exist_ok=True)
    out, err = outputs.parent / f"{name}.stdout", outputs.parent / f"{name}.stderr"
    cmd = [VPCFRAME, *args, f"paths.outputs={outputs}", f"paths.cache={cache}"]
    proc = subprocess.Popen(cmd, stdout=out.open("w"), stderr=err.open("w"), env=env,
                            cwd=outputs.parent)
    return Started(proc, out, err)
