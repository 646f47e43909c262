"""SLURM facts of a job, as tags of its MLflow run (read from the environment SLURM sets).

``slurm.job_id`` (``SLURM_JOB_ID``: the task's own id), ``slurm.array_job_id`` and
``slurm.array_task_id`` (an array job: submitit's sweep), ``slurm.node`` (``SLURMD_NODENAME``),
``slurm.partition``, ``slurm.restart_count`` (``SLURM_RESTART_COUNT``: 1 in a job requeued
once). Outside SLURM: no tags.
"""

from __future__ import annotations

import os
from typing import Mapping

#: tag -> environment variable.
SLURM_TAGS = {
    "slurm.job_id": "SLURM_JOB_ID",
    "slurm.array_job_id": "SLURM_ARRAY_JOB_ID",
    "slurm.array_task_id": "SLURM_ARRAY_TASK_ID",
    "slurm.node": "SLURMD_NODENAME",
    "slurm.partition": "SLURM_JOB_PARTITION",
    "slurm.restart_count": "SLURM_RESTART_COUNT",
}


def slurm_tags(env: Mapping[str, str] | None = None) -> dict[str, str]:
    """The :data:`SLURM_TAGS` whose variable is set in ``env`` (default ``os.environ``)."""
    env = os.environ if env is None else env
    return {tag: env[var] for tag, var in SLURM_TAGS.items() if env.get(var)}


def requeued(env: Mapping[str, str] | None = None) -> bool:
    """Whether this is a SLURM job that was requeued (``SLURM_RESTART_COUNT`` > 0): its fit
    resumes from the resume checkpoint (vpcframe/cli/slurm_requeue.py)."""
    env = os.environ if env is None else env
    return str(env.get("SLURM_RESTART_COUNT") or "0").strip() not in ("", "0")
