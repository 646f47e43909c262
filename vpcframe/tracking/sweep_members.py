"""The runs that make up a sweep: its parent's children, and the earlier FINISHED runs that a
resumed sweep (``tracking.skip_completed=true``) reused instead of running the job again.

A skipped job tags the sweep's parent run ``vpcframe.reused.<run id> = <run name>``
(:func:`note_reused_run`), so the parent's report (``tracking.report_at_end``, or
``vpcframe-report --parent-run`` any time later) has every job of the sweep's configuration.
"""

from __future__ import annotations

import logging
from typing import Mapping

from mlflow.entities import Run
from mlflow.tracking import MlflowClient

from vpcframe.tracking.names import REUSED_TAG_PREFIX

log = logging.getLogger(__name__)


def note_reused_run(client: MlflowClient, run: Run, parent_run_id: str | None) -> None:
    """Record on the sweep's parent run (``parent_run_id``; ``None``: not in a sweep, nothing
    to do) that a skipped job reused the FINISHED ``run``. A failure only warns: the job's
    result is already known."""
    if not parent_run_id or parent_run_id == run.info.run_id:
        return
    try:
        client.set_tag(parent_run_id, REUSED_TAG_PREFIX + run.info.run_id, run.info.run_name or "")
    except Exception as exc:  # noqa: BLE001 - the report then misses one row, which it says
        log.warning("could not record the reused run %s on the sweep's parent run %s: %s",
                    run.info.run_id, parent_run_id, exc)


def reused_run_ids(parent_tags: Mapping[str, str]) -> list[str]:
    """The ids of the earlier runs a sweep reused, from its parent run's tags (sorted)."""
    return sorted(k[len(REUSED_TAG_PREFIX):] for k in parent_tags if k.startswith(REUSED_TAG_PREFIX))
