"""Check a SLURM launcher's request against its partition before anything is submitted.

A request no node of the partition can satisfy is accepted by ``sbatch`` and then waits
forever (``Reason=PartitionConfig``). :class:`SweepPreflightCallback` (``hydra.callbacks``,
before the sweep's parent run is created) reads the partition with ``scontrol show partition``
and its nodes with ``sinfo`` and stops the sweep with one line naming the key, e.g.
``vpcframe: error: hydra.launcher.cpus_per_task=4 > 2 CPUs on partition debug``. Checked:
the partition exists and is UP, ``nodes``, ``cpus_per_task * tasks_per_node`` (CPUs of the
largest node), ``mem_gb`` (its memory, and MaxMemPerNode), ``gpus_per_node`` (its ``gpu`` GRES),
``timeout_min`` (MaxTime). Other launchers: nothing is checked.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from dataclasses import dataclass
from typing import Any

from hydra.experimental.callback import Callback


class PreflightError(ValueError):
    """The request cannot run on the partition (the message is the one line)."""


@dataclass(frozen=True)
class Partition:
    """What the partition offers: per-node maxima over its nodes; ``max_time_min`` None: no limit."""

    name: str
    state: str
    nodes: int
    cpus: int
    memory_mb: int
    gpus: int
    max_time_min: int | None
    max_mem_per_node_mb: int | None


def _run(cmd: list[str]) -> str:
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    if proc.returncode != 0:
        raise PreflightError(f"`{' '.join(cmd)}` failed: {' '.join(proc.stderr.split()) or proc.returncode}")
    return proc.stdout


def slurm_minutes(text: str) -> int | None:
    """A SLURM time (``INFINITE``, ``30``, ``2:00:00``, ``1-12:00:00``...) in whole minutes."""
    text = text.strip()
    if text.upper() in ("INFINITE", "UNLIMITED", "NONE", ""):
        return None
    days, _, rest = text.rpartition("-")
    parts = [int(p) for p in rest.split(":")]
    if days:  # days-hours[:minutes[:seconds]]
        parts += [0] * (3 - len(parts))
        h, m, s = parts
    elif len(parts) == 3:
        h, m, s = parts
    elif len(parts) == 2:
        h, m, s = 0, parts[0], parts[1]
    else:
        h, m, s = 0, parts[0], 0
    return int(days or 0) * 1440 + h * 60 + m + (1 if s else 0)


def _gpus(gres: str) -> int:
    """GPUs in a GRES string (``gpu:2``, ``gpu:a100:4(S:0-1)``, ``(null)``)."""
    return sum(int(m.group(1)) for m in re.finditer(r"gpu(?::[A-Za-z0-9_-]+)?:(\d+)", gres))


def read_partition(name: str | None) -> Partition:
    """The partition ``name`` (None: the default one) from ``scontrol`` and ``sinfo``."""
    if shutil.which("scontrol") is None or shutil.which("sinfo") is None:
        raise PreflightError("a SLURM launcher, but scontrol/sinfo are not on PATH (run from a "
                             "login node of the cluster; a test cluster needs SLURM_CONF)")
    found = {}
    for line in _run(["scontrol", "show", "partition", "-o"]).splitlines():
        fields = dict(f.split("=", 1) for f in line.split() if "=" in f)
        if "PartitionName" in fields:
            found[fields["PartitionName"]] = fields
    if name is None:
        name = next((n for n, f in found.items() if f.get("Default") == "YES"), None)
        if name is None:
            raise PreflightError("hydra.launcher.partition=null and the cluster has no default "
                                 f"partition (partitions: {', '.join(found) or 'none'})")
    if name not in found:
        raise PreflightError(f"hydra.launcher.partition={name}: no such partition on this cluster "
                             f"(partitions: {', '.join(found) or 'none'})")
    fields = found[name]
    nodes = [line.split("|") for line in
             _run(["sinfo", "-h", "-N", "-p", name, "-o", "%N|%c|%m|%G"]).splitlines() if line]
    max_mem = fields.get("MaxMemPerNode", "UNLIMITED")
    return Partition(
        name=name, state=fields.get("State", "UP"), nodes=len({n[0] for n in nodes}),
        cpus=max((int(n[1]) for n in nodes), default=0),
        memory_mb=max((int(re.sub(r"\D", "", n[2]) or 0) for n in nodes), default=0),
        gpus=max((_gpus(n[3]) for n in nodes), default=0),
        max_time_min=slurm_minutes(fields.get("MaxTime", "INFINITE")),
        max_mem_per_node_mb=None if max_mem in ("UNLIMITED", "0") else int(re.sub(r"\D", "", max_mem)))


def check_request(launcher: Any, part: Partition) -> None:
    """Raise :class:`PreflightError` naming the first key of ``hydra.launcher`` that ``part``
    cannot satisfy."""
    where = f"on partition {part.name}"
    if part.state != "UP":
        raise PreflightError(f"hydra.launcher.partition={part.name}: the partition is {part.state}")
    nodes = int(launcher.get("nodes") or 1)
    if nodes > part.nodes:
        raise PreflightError(f"hydra.launcher.nodes={nodes} > {part.nodes} nodes {where}")
    cpus, tasks = int(launcher.get("cpus_per_task") or 1), int(launcher.get("tasks_per_node") or 1)
    if cpus * tasks > part.cpus:
        per = f" x tasks_per_node={tasks}" if tasks > 1 else ""
        raise PreflightError(f"hydra.launcher.cpus_per_task={cpus}{per} > {part.cpus} CPUs {where}")
    mem_gb = launcher.get("mem_gb")
    if mem_gb:
        limit = min(part.memory_mb, part.max_mem_per_node_mb or part.memory_mb)
        if float(mem_gb) * 1024 > limit:
            raise PreflightError(f"hydra.launcher.mem_gb={mem_gb} > {limit / 1024:.1f} GB of memory "
                                 f"per node {where}")
    gpus = launcher.get("gpus_per_node")
    n_gpus = int(str(gpus).rpartition(":")[2]) if gpus not in (None, "", 0) else 0
    if n_gpus > part.gpus:
        raise PreflightError(f"hydra.launcher.gpus_per_node={gpus} > {part.gpus} GPUs {where}")
    timeout = launcher.get("timeout_min")
    if timeout and part.max_time_min is not None and int(timeout) > part.max_time_min:
        raise PreflightError(f"hydra.launcher.timeout_min={timeout} > MaxTime {part.max_time_min} "
                             f"min {where}")
    if tasks > 1:  # vpcframe/training/rank_launch.py: the job would fail in every task
        raise PreflightError(f"hydra.launcher.tasks_per_node={tasks}: each task would run the whole "
                             "job, with its own MLflow run; use 1 task per job and let "
                             "trainer.strategy=ddp_spawn start the ranks (trainer=ddp)")


def is_slurm_launcher(launcher: Any) -> bool:
    return str(launcher.get("_target_", "")).endswith("SlurmLauncher")


class SweepPreflightCallback(Callback):
    """``on_multirun_start``, before the sweep's parent run is created: a sweeper class with a
    static ``preflight(config)`` (hydra/sweeper=vpc_optuna) checks its options; for a SLURM
    launcher, :func:`check_request`, then :func:`vpcframe.cli.slurm_cancel.cancel_on_signal` and
    :func:`vpcframe.cli.slurm_pending.watch_pending` (stopped at ``on_multirun_end``).
    A failure stops the sweep with one line (SystemExit: Hydra would run the jobs anyway)."""

    def on_multirun_start(self, config: Any, **kwargs: Any) -> None:
        from hydra.utils import get_class

        check = getattr(get_class(str(config.hydra.sweeper._target_)), "preflight", None)
        try:
            if check is not None:
                check(config)
        except Exception as exc:
            text = str(exc) if str(exc).startswith("vpcframe:") else f"vpcframe: error: {exc}"
            raise SystemExit(text) from exc
        launcher = config.hydra.launcher
        if not is_slurm_launcher(launcher):
            return
        try:
            part = read_partition(launcher.get("partition"))
            check_request(launcher, part)
        except (PreflightError, subprocess.TimeoutExpired) as exc:
            raise SystemExit(f"vpcframe: error: {exc}") from exc
        from pathlib import Path

        from vpcframe.cli.slurm_cancel import cancel_on_signal
        from vpcframe.cli.slurm_pending import watch_pending

        folder = Path(str(launcher.get("submitit_folder", ""))).parent  # <sweep dir>/.submitit/%j
        if folder.name != ".submitit":
            folder = Path(str(config.hydra.sweep.dir)) / ".submitit"
        cancel_on_signal(folder)
        watch_pending(folder)  # #23: a job that can never start is cancelled

    def on_multirun_end(self, config: Any, **kwargs: Any) -> None:
        from vpcframe.cli.slurm_pending import stop_watching

        stop_watching()  # (the callback holds no thread state: it is pickled with the jobs)
