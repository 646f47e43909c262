"""What a sweep stopped by a signal did, in one line (``vpcframe.cli.app`` prints it).

A signal that reaches the sweeping process ends the sweep's parent run KILLED (not FAILED: the
sweep was stopped, nothing in it failed), whether it arrived during a job (that job's run ends
KILLED, its folder is marked INTERRUPTED) or between two jobs (no job has either). The line
names the jobs by their index in the sweep and their run name, and for Hydra's basic sweeper
how many jobs never started, e.g.::

    vpcframe: interrupted by SIGTERM (sweep: 2 of 4 jobs FINISHED (#0 location K=8, #1 time K=8);
    2 never started; sweep parent run 3f.. ended KILLED)
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

from omegaconf import DictConfig

from vpcframe.tracking import names


def expected_jobs(config: DictConfig) -> int | None:
    """The number of jobs Hydra's basic sweeper will launch for this multirun, or ``None`` for
    another sweeper (an Optuna study's budget is its own)."""
    if not str(config.hydra.sweeper.get("_target_", "")).endswith("BasicSweeper"):
        return None
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    params = config.hydra.sweeper.get("params") or {}
    lines = [f"{key}={value}" for key, value in params.items()] + list(config.hydra.overrides.task)
    try:
        batches = BasicSweeper.split_arguments(OverridesParser.create().parse_overrides(lines), None)
    except Exception:  # Hydra reports a bad override itself
        return None
    return sum(len(batch) for batch in batches)


def _job_index(run: Any) -> int:
    """The job's index in the sweep: its folder's name (``<sweep dir>/<index>``), else -1."""
    name = Path(run.data.tags.get("vpcframe.output_dir", "")).name
    return int(name) if name.isdigit() else -1


def superseded_removed(children: Sequence[Any]) -> list[Any]:
    """``children`` without the runs that a later child resumed (tag
    ``vpcframe.resumed_from_run``): a SLURM job requeued at its time limit leaves a KILLED run
    that its requeued job continued (docs/SCALE.md), which must not make the sweep FAILED."""
    resumed = {run.data.tags.get(names.RESUMED_FROM_TAG) for run in children}
    return [run for run in children if run.info.run_id not in resumed]


def describe(children: Sequence[Any], expected: int | None, parent_id: str,
             status: str = "KILLED") -> str:
    """The line for a sweep stopped by a signal (module docstring); ``children`` are MLflow
    runs; ``status``: how the parent run ended."""
    by_status: dict[str, list[str]] = {}
    for run in sorted(children, key=_job_index):
        label = f"#{_job_index(run)} {run.info.run_name}".replace("#-1 ", "")
        by_status.setdefault(run.info.status, []).append(label)
    started = len(children)
    total = f" of {expected}" if expected is not None else ""
    parts = []
    for child_status, labels in by_status.items():
        what = {"KILLED": "KILLED, job folder marked INTERRUPTED"}.get(child_status, child_status)
        noun = "job" if len(labels) == 1 and not (total and not parts) else "jobs"
        parts.append(f"{len(labels)}{total if not parts else ''} {noun} {what} ({', '.join(labels)})")
    if not parts:
        parts.append(f"no job{total} had started")
    if expected is not None and expected > started and children:
        parts.append(f"{expected - started} never started")
    return "(sweep: " + "; ".join(parts) + f"; sweep parent run {parent_id} ended {status})"
