"""How a vpcframe job may train on several devices (docs/SCALE.md, "Distributed training").

A job is one process that owns its MLflow run and its folder, so its ranks must be started
*inside* it: strategies that spawn or fork them (``ddp_spawn``, ``ddp_fork``, ...). Two other
ways would make every rank a job of its own, each with its own MLflow run, writing the same job
folder, and are refused before any work (:func:`check_rank_launch`):

- Lightning's other multi-device strategies (``ddp``, ``fsdp``, ``deepspeed``, and ``auto``
  with several devices) start ranks 1..N-1 by running the whole command again;
- SLURM tasks started together (``hydra.launcher.tasks_per_node`` > 1, ``srun -n N``): each
  task runs the job.

Inside a SLURM job, Lightning would take its world size from SLURM's task count (1) and leave
spawned ranks in worlds of their own; :func:`cluster_plugins` gives the spawning strategies
Lightning's own environment instead, which wires the ranks it starts.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

#: Substrings of the Lightning strategies that start their ranks inside the job's process.
IN_PROCESS_LAUNCH = ("spawn", "fork", "notebook")

#: Strategies that run one process whatever ``devices`` says.
SINGLE_PROCESS = ("dp", "single_device", "single_xla")


def device_count(devices: Any) -> int | None:
    """The number of devices ``trainer.devices`` asks for: an integer, a list of device ids,
    or a string of either; ``None`` when only Lightning can tell (``auto``, ``-1``)."""
    if isinstance(devices, bool):
        return None
    if isinstance(devices, str):
        text = devices.strip()
        if "," in text:
            return len([d for d in text.split(",") if d.strip()])
        if not text.lstrip("-").isdigit():
            return None
        devices = int(text)
    if isinstance(devices, int):
        return devices if devices >= 0 else None
    if isinstance(devices, Sequence) or hasattr(devices, "__len__"):
        return len(devices)
    return None


def _several_ranks(trainer: Any) -> bool:
    """Whether ``trainer`` (the ``trainer`` section) asks for more than one device with a
    strategy that runs a process per device."""
    count = device_count(trainer.devices)
    return count is not None and count > 1 and str(trainer.strategy) not in SINGLE_PROCESS


def spawns_ranks(trainer: Any) -> bool:
    """Whether ``trainer`` trains on several devices with ranks started inside the job's
    process."""
    return _several_ranks(trainer) and any(w in str(trainer.strategy) for w in IN_PROCESS_LAUNCH)


def check_rank_launch(trainer: Any, environ: Mapping[str, str] | None = None) -> None:
    """Raise ``ValueError`` (one line naming the keys) when this job would not be the only
    process of its run (see the module docstring)."""
    environ = os.environ if environ is None else environ
    tasks = int(str(environ.get("SLURM_STEP_NUM_TASKS") or 1))
    if tasks > 1:
        raise ValueError(
            f"this job is one of {tasks} SLURM tasks started together (hydra.launcher.tasks_per_node "
            "or srun -n): each task would run the whole job, with its own MLflow run, in the same "
            "job folder; start one task per job (hydra.launcher.tasks_per_node=1) and let "
            "trainer.strategy=ddp_spawn start the ranks inside it")
    if not _several_ranks(trainer) or spawns_ranks(trainer):
        return
    raise ValueError(
        f"trainer.strategy={trainer.strategy} with trainer.devices={trainer.devices} starts ranks 1..N-1 by "
        "running the whole vpcframe command again (Lightning's subprocess launcher): each rank "
        "would create its own MLflow run and write the same job folder; use "
        "trainer.strategy=ddp_spawn (trainer=ddp on GPUs, trainer=ddp_cpu on CPUs)")


def cluster_plugins(trainer: Any) -> list[Any]:
    """The ``plugins`` of the job's ``pl.Trainer``: Lightning's own cluster environment when
    the strategy spawns the ranks (so SLURM's single task does not set the world size), none
    otherwise (Lightning detects it)."""
    if not spawns_ranks(trainer):
        return []
    from lightning_fabric.plugins.environments import LightningEnvironment

    return [LightningEnvironment()]


__all__ = ["check_rank_launch", "cluster_plugins", "device_count", "spawns_ranks"]
