"""Hydra callback: one MLflow parent run per multirun sweep, its jobs' runs as children."""

from __future__ import annotations

import atexit
import logging
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from vpcframe.tracking import names
from vpcframe.tracking.redact import secrets_of_command_line

if TYPE_CHECKING:  # mlflow is imported when a sweep starts, not when Hydra builds the callback
    from mlflow.tracking import MlflowClient

log = logging.getLogger(__name__)

#: Longest run name MLflow's SQL stores keep (``VARCHAR(250)``; PostgreSQL rejects longer ones).
MAX_RUN_NAME_LENGTH = 250


class MlflowSweepCallback(Callback):
    """Creates the parent run at ``on_multirun_start`` and ends it at ``on_multirun_end``.

    Jobs find the parent through the ``VPCFRAME_MLFLOW_PARENT_RUN_ID`` environment variable,
    which launchers' worker processes inherit. The parent ends FAILED if any child failed (or if
    the sweep aborts before ``on_multirun_end``), FINISHED otherwise.

    Creating the parent run prepares the store and the experiment once, under a file lock
    (:func:`vpcframe.tracking.store.prepare_store`, via ``start_job_run``), before any job
    starts, so parallel jobs find both ready. With ``tracking.report_at_end=true`` the
    ``vpcframe-report`` table of the sweep's children (grouped by ``tracking.report_group_by``)
    is written to ``<sweep dir>/report`` and logged to the parent run under ``report/`` at
    ``on_multirun_end``.
    """

    def __init__(self) -> None:
        self._client: MlflowClient | None = None
        self._run_id: str | None = None

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        # Hydra turns a callback's exception into a warning and runs the jobs anyway (without
        # a parent run, or with a report that cannot be made): stop the sweep instead.
        try:
            self._start(config)
        except Exception as exc:
            log.error("the sweep cannot start: %s", exc)
            raise SystemExit(f"vpcframe: error: the sweep cannot start: {exc}") from exc

    def _start(self, config: DictConfig) -> None:
        from vpcframe.tracking.mlflow_run import SWEEP_PARENT_ENV, start_job_run

        if config.tracking.get("report_at_end"):
            _report_options(config, "check")  # a bad group-by key fails before any job runs
        redactor = secrets_of_command_line(sys.argv[1:], os.environ, str(config.tracking.uri))
        overrides = redactor(" ".join(config.hydra.overrides.task))  # no URI credentials
        run = start_job_run(
            tracking_uri=str(config.tracking.uri),
            experiment=str(config.tracking.experiment),
            run_name=_run_name(overrides),
            tags={names.SWEEP_PARENT_TAG: "true", names.OVERRIDES_TAG: overrides},
            artifact_location=config.tracking.get("artifact_location"),
        )
        run.log_params({"sweep.overrides": overrides or "(none)"})
        self._client, self._run_id = run.client, run.run_id
        os.environ[SWEEP_PARENT_ENV] = run.run_id
        atexit.register(self._end, aborted=True)
        log.info("MLflow parent run %s for this sweep", run.run_id)

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        if config.tracking.get("report_at_end") and self._run_id is not None:
            self._report(config, self._run_id)
        self._end(aborted=False)

    def _report(self, config: DictConfig, run_id: str) -> None:
        """Build the sweep's report on its parent run; a sweep without finished children (all
        skipped, or all failed) gets a warning instead."""
        from vpcframe.report.build import build_report
        from vpcframe.report.runs import ReportError

        try:
            report = build_report(_report_options(config, run_id))
        except ReportError as exc:
            log.warning("no sweep report: %s", exc)
            return
        log.info("sweep report (logged to parent run %s under report/, files in %s):\n%s",
                 run_id, report.files[0].parent, report.text)

    def _end(self, aborted: bool) -> None:
        if self._client is None or self._run_id is None:
            return
        from vpcframe.tracking.mlflow_run import SWEEP_PARENT_ENV

        client, run_id = self._client, self._run_id
        self._client = self._run_id = None
        os.environ.pop(SWEEP_PARENT_ENV, None)
        run = client.get_run(run_id)
        children = client.search_runs(
            [run.info.experiment_id], filter_string=f"tags.`{names.PARENT_RUN_TAG}` = '{run_id}'"
        )
        failed = aborted or any(child.info.status != "FINISHED" for child in children)
        client.set_terminated(run_id, "FAILED" if failed else "FINISHED")


def _report_options(config: DictConfig, parent_run: str) -> Any:
    """``ReportOptions`` of the sweep report (validates ``tracking.report_group_by``)."""
    from vpcframe.report.build import ReportOptions
    from vpcframe.report.columns import check_group_keys

    group_by = list(config.tracking.get("report_group_by") or [])
    check_group_keys(group_by, "tracking.report_group_by")
    return ReportOptions(
        tracking_uri=str(config.tracking.uri),
        experiment=str(config.tracking.experiment),
        parent_run=parent_run,
        group_by=group_by,
        out_dir=Path(str(config.hydra.sweep.dir)) / "report",
    )


def _run_name(overrides: str) -> str:
    """``"sweep <overrides>"``, cut to :data:`MAX_RUN_NAME_LENGTH` characters (ending ``...``)."""
    name = f"sweep {overrides}" if overrides else "sweep"
    if len(name) > MAX_RUN_NAME_LENGTH:
        name = name[: MAX_RUN_NAME_LENGTH - 3] + "..."
    return name
