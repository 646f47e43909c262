"""Hydra callback: one MLflow parent run per multirun sweep, its jobs' runs as children."""

from __future__ import annotations

import atexit
import logging
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from vpcframe.tracking import names, owner, sweep_summary
from vpcframe.tracking.sweep_labels import sweep_overrides, sweep_title, swept_keys

if TYPE_CHECKING:  # mlflow is imported when a sweep starts, not when Hydra builds the callback
    from vpcframe.tracking.mlflow_run import JobRun

log = logging.getLogger(__name__)

#: The sweep callback whose parent run is open in this process (for :func:`end_after_signal`).
_OPEN: list[MlflowSweepCallback] = []


class MlflowSweepCallback(Callback):
    """Creates the parent run at ``on_multirun_start`` and ends it at ``on_multirun_end``.

    Jobs find the parent through the ``VPCFRAME_MLFLOW_PARENT_RUN_ID`` environment variable,
    which launchers' worker processes inherit. The parent ends (:func:`sweep_status`)
    FINISHED when every child finished, KILLED when a signal stopped the sweep (it aborts
    before ``on_multirun_end`` and the job the signal reached ended KILLED), FAILED otherwise
    (a child failed, or the sweep aborted on an error).

    The parent's lifetime spans two Hydra callbacks (and an ``atexit`` hook for a sweep that
    aborts), so it is not a ``with`` block as a job's run is: its status comes from its
    children's, which each job's :class:`~vpcframe.tracking.mlflow_run.JobRun` set.

    Creating the parent run prepares the store and the experiment once, under a file lock
    (:func:`vpcframe.tracking.store.prepare_store`, via ``start_job_run``), before any job
    starts, so parallel jobs find both ready. At ``on_multirun_end`` the ``vpcframe-report``
    table of the sweep's runs (its children and the earlier runs it reused; grouped by
    ``tracking.report_group_by``) is written to ``<sweep dir>/report`` and logged to the parent
    run: files under ``report/`` (with plots when ``tracking.report_at_end=true``), Table 1 as
    its description, ``<group>/<metric>_mean|_std|_n`` metrics (:mod:`vpcframe.report.parent`).
    """

    def __init__(self) -> None:
        self._run: JobRun | None = None
        self._expected: int | None = None

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        # Hydra turns a callback's exception into a warning and runs the jobs anyway (without
        # a parent run, or with a report that cannot be made): stop the sweep instead.
        try:
            self._start(config)
        except Exception as exc:
            log.error("the sweep cannot start: %s", exc)
            raise SystemExit(f"vpcframe: error: the sweep cannot start: {exc}") from exc

    def _start(self, config: DictConfig) -> None:
        from vpcframe.tracking.job import Job
        from vpcframe.tracking.mlflow_run import SWEEP_PARENT_ENV

        # #20: the same run start as a job's (typed tracking section, redacted overrides).
        job = Job.for_sweep(config)
        _report_options(config, "check")  # a bad group-by key fails before any job runs
        tags = _sweep_tags(config, job.redactor)
        # Owned by this process like a job's run, so a SIGKILLed sweep's parent is ended FAILED
        # by the next job's stale-run check or `vpcframe-runs cleanup` (vpcframe.tracking.owner).
        run = job.start_run(tags[names.SWEEP_TAG],
                            {names.SWEEP_PARENT_TAG: "true", **tags, **owner.owner_tags()})
        run.log_params({names.SWEEP_OVERRIDES_PARAM: job.overrides or "(none)"})
        self._run = run
        _OPEN[:] = [self]
        self._expected = sweep_summary.expected_jobs(config)  # for the line after a signal
        os.environ[SWEEP_PARENT_ENV] = run.run_id
        atexit.register(self._end, aborted=True)
        log.info("MLflow parent run %s for this sweep", run.run_id)

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        if self._run is not None:
            self._report(config, self._run.run_id)
        self._end(aborted=False)

    def _report(self, config: DictConfig, run_id: str) -> None:
        """Build the sweep's report on its parent run (Table 1 as its description, the
        headline metrics per group, the files under ``report/``; the plots with
        ``tracking.report_at_end``); a sweep without any finished run gets a warning instead."""
        from vpcframe.report.build import build_report

        try:
            report = build_report(_report_options(config, run_id))
        except Exception as exc:  # noqa: BLE001 - no finished run, or a lost store: the parent still ends
            log.warning("no sweep report: %s", exc)
            return
        if config.tracking.get("report_at_end"):
            log.info("sweep report (logged to parent run %s under report/, files in %s):\n%s",
                     run_id, report.files[0].parent, report.text)

    def _end(self, aborted: bool, stopped: str | None = None) -> str | None:
        """End the parent run. A stopped sweep (``stopped``: the status, KILLED after a
        signal, FAILED for a SLURM job that can never start) ends with that status and returns
        the line that says what the jobs did (:mod:`vpcframe.tracking.sweep_summary`)."""
        if self._run is None:
            return None
        from vpcframe.tracking.mlflow_run import SWEEP_PARENT_ENV

        run, self._run = self._run, None
        _OPEN.clear()
        os.environ.pop(SWEEP_PARENT_ENV, None)
        children = run.client.search_runs(
            [run.experiment_id], filter_string=f"tags.`{names.PARENT_RUN_TAG}` = '{run.run_id}'"
        )
        children = sweep_summary.superseded_removed(children)
        run.end(stopped or sweep_status(aborted, [child.info.status for child in children]))
        return sweep_summary.describe(children, self._expected, run.run_id, stopped) if stopped else None


def end_after_signal(status: str = "KILLED") -> str | None:
    """A signal (or, ``status="FAILED"``, a SLURM job that can never start) stopped this
    process's sweep (vpcframe.cli.app): end its parent run with ``status`` and return the line
    naming what its jobs did; ``None`` when no sweep is open here."""
    return _OPEN[0]._end(aborted=True, stopped=status) if _OPEN else None


def sweep_status(aborted: bool, children: list[str]) -> str:
    """The status of a sweep's parent run, from whether the sweep ``aborted`` (ended before
    ``on_multirun_end``) and its ``children``'s statuses.

    ``KILLED`` when it aborted and a child ended KILLED (a signal stopped the job it reached,
    and with it the sweep); ``FAILED`` when it aborted otherwise or a child did not finish;
    ``FINISHED`` when it completed and every child finished.
    """
    if aborted and "KILLED" in children:
        return "KILLED"
    if aborted or any(status != "FINISHED" for status in children):
        return "FAILED"
    return "FINISHED"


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
        plots=bool(config.tracking.get("report_at_end")),
    )


def _sweeper_params(config: DictConfig) -> dict[str, str]:
    params = config.hydra.sweeper.get("params") or {}
    return {str(k): str(v) for k, v in params.items()}


def _sweep_tags(config: DictConfig, redactor: Any) -> dict[str, str]:
    """The parent's tags for the UI: its title (its name, and a tag of every child), the swept
    keys and the sweeper's own params (with the overrides tag: all that the sweep varies)."""
    task = [str(o) for o in config.hydra.overrides.task]
    overrides = sweep_overrides(task, _sweeper_params(config))
    title = sweep_title(task, _sweeper_params(config), config.hydra.sweeper.get("n_trials"))
    tags = {names.SWEEP_TAG: redactor(title),
            names.SWEPT_KEYS_TAG: ",".join(swept_keys(overrides))}
    own = overrides[: len(overrides) - len(task)]  # those the command line does not override
    if own:
        tags[names.SWEEPER_PARAMS_TAG] = redactor(" ".join(own))
    return tags
