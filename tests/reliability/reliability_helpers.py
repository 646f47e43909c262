"""Start ``vpcframe`` as a real process, wait for a log line, send a signal, read the store."""

from __future__ import annotations

import os
import re
import signal
import subprocess
from dataclasses import dataclass
from pathlib import Path

from mlflow.tracking import MlflowClient

from vpcframe.testing import console_script
from vpcframe.testing.console import wait_until

VPCFRAME = console_script("vpcframe")

#: A small, quick job: tiny world, a fraction of an epoch, no plots.
TINY = ["dataset=synthetic", "dataset.preset=tiny", "trainer.max_epochs=1",
        "trainer.enable_progress_bar=false"]


@dataclass
class Job:
    proc: subprocess.Popen
    outputs: Path
    log_path: Path
    err_path: Path

    @property
    def stdout(self) -> str:
        return self.log_path.read_text(errors="replace")

    @property
    def stderr(self) -> str:
        return self.err_path.read_text(errors="replace")

    def wait_for(self, pattern: str, timeout: float = 300.0, interval: float = 0.1) -> None:
        """Block until ``pattern`` (a regex) appears in the job's stdout (polled every
        ``interval`` seconds)."""
        rx = re.compile(pattern, flags=re.M)
        wait_until(lambda: bool(rx.search(self.stdout)), timeout, repr(pattern), self.proc,
                   interval=interval, details=lambda: f"{self.stdout[-3000:]}\n{self.stderr[-3000:]}")

    def finish(self, timeout: float = 300.0) -> int:
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            raise

    def send(self, signum: int) -> None:
        self.proc.send_signal(signum)


def env_without_tracking(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items()
           if k not in ("MLFLOW_TRACKING_URI", "HYDRA_FULL_ERROR")}
    env.update(extra)
    return env


def start(args: list[str], outputs: Path, cache: Path, env: dict[str, str] | None = None) -> Job:
    """Start ``vpcframe <args> paths.outputs=<outputs> paths.cache=<cache>`` in the background."""
    outputs.mkdir(parents=True, exist_ok=True)
    log_path, err_path = outputs.parent / f"{outputs.name}.stdout", outputs.parent / f"{outputs.name}.stderr"
    cmd = [VPCFRAME, *args, f"paths.outputs={outputs}", f"paths.cache={cache}"]
    proc = subprocess.Popen(cmd, stdout=log_path.open("w"), stderr=err_path.open("w"),
                            env=env or env_without_tracking(), cwd=outputs.parent)
    return Job(proc, outputs, log_path, err_path)


def run(args: list[str], outputs: Path, cache: Path, env: dict[str, str] | None = None,
        timeout: float = 600.0) -> Job:
    job = start(args, outputs, cache, env)
    job.finish(timeout)
    return job


def only_run(uri: str, experiment: str = "vpcframe"):
    client = MlflowClient(uri)
    exp = client.get_experiment_by_name(experiment)
    assert exp is not None, f"no experiment {experiment!r} in {uri}"
    runs = client.search_runs([exp.experiment_id])
    assert len(runs) == 1, [r.info.status for r in runs]
    return runs[0]


def job_dirs(outputs: Path) -> list[Path]:
    return sorted(p.parent for p in outputs.glob("runs/*/*/.hydra"))


SIGNALS = {"SIGTERM": signal.SIGTERM, "SIGINT": signal.SIGINT}
