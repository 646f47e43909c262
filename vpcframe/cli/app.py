"""The ``vpcframe`` console script: a Hydra app that runs one experiment per job.

    vpcframe                                   # the default experiment
    vpcframe strategy=time strategy.K=100      # any plugin by its entry-point name
    vpcframe -m strategy=time,location seed=0,1   # a sweep (one MLflow parent run)
    vpcframe --cfg job                         # print the composed config
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
from typing import Iterator

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from vpcframe.cli import help_fast, interpreter, outcome, signals, slurm_requeue
from vpcframe.cli.slurm_pending import SlurmJobStuck
from vpcframe.config.plugin_overrides import apply_plugin_switches, check_argv
from vpcframe.config.store import register_configs
from vpcframe.plugins.registry import PluginError
from vpcframe.tracking.redact import install_redaction, secrets_of_command_line
from vpcframe.tracking.slurm import requeued

log = logging.getLogger("vpcframe")


def run_job(cfg: DictConfig) -> float | None:
    """One Hydra job: validate, open the MLflow run, run the experiment, record it, end the run.

    Returns the value of ``tracking.objective`` (default ``test/sr_top5``; always to maximise)
    for Hydra sweepers. With ``tracking.skip_completed`` a job whose config already has a
    FINISHED run returns that run's objective without running (``vpcframe.tracking.completed``).
    The sequence is :class:`vpcframe.tracking.job.Job`'s; how a failed or interrupted job ends
    is :mod:`vpcframe.cli.outcome`.
    """
    # Imported here, not at the top: `vpcframe --help` / `--cfg job` never load torch or mlflow.
    with interpreter.long_lived_imports():
        from vpcframe.pipeline import run_experiment
        from vpcframe.tracking.job import Job
        from vpcframe.training.allocator import apply_allocator_policy

    signals.install()
    job = Job.from_hydra(cfg, HydraConfig.get())  # secrets redacted from here on
    with _ended(job, running=False):
        run = job.validate(cfg)  # the frozen run object: every parameter checked, before any work
        apply_allocator_policy(run.config.trainer.allocator)  # before the first big buffer
        done = job.completed_metrics()  # tracking.skip_completed: a FINISHED run answers
        if done is not None:
            return job.objective.value(done)
        if requeued():  # #23: this folder's job continues: its marker is stale
            for marker in (outcome.INTERRUPTED_MARKER, outcome.FAILED_MARKER):
                (job.dir / marker).unlink(missing_ok=True)
        with signals.deferred():
            mlflow_run = job.start()
        outcome.on_run_started(mlflow_run, job.dir, job.redactor)  # #27: owner tags, last-chance write
    # Leaving the block ends the run FINISHED, or FAILED / KILLED by the exception that leaves
    # it (JobRun); the job folder's marker and error.txt come first (outcome).
    with _ended(job, running=True), mlflow_run, outcome.recorded(mlflow_run, job.dir, job.redactor):
        recorder, checkpoints = job.begin(mlflow_run, stop_softly=signals.stop_softly)
        result = run_experiment(run, recorder, checkpoints)
        recorder.finished(result)
    return job.objective.value(result.metrics)


@contextlib.contextmanager
def _ended(job, running: bool) -> Iterator[None]:
    """How an exception leaves the job: before its run exists (``running=False``) the job
    folder is marked here (inside the run, :func:`outcome.recorded` does); a user error
    becomes one line (:func:`_user_error`); Lightning's SIGTERM exit becomes
    :class:`~vpcframe.cli.signals.JobInterrupted`."""
    try:
        yield
    except BaseException as caught:
        exc = outcome.as_interrupt(caught) if running else caught
        slurm_requeue.requeue_after(exc)  # #23: a SLURM job at its time limit: requeued (exits)
        if not running and not isinstance(caught, Exception):
            raise
        if running:
            signals.worker_job_ended(exc)  # #27: a joblib worker tells the sweep it has unwound
        if not running:
            outcome.mark_job_dir(job.dir, exc, job.redactor)
        if isinstance(exc, Exception) and outcome.is_user_error(exc):
            raise _user_error(exc, job.redactor) from exc
        if exc is not caught:
            raise exc from caught
        raise


def _user_error(exc: BaseException, redactor) -> BaseException:
    """What to raise for a user error (:func:`vpcframe.cli.outcome.is_user_error`).

    In a single run: the one line ``vpcframe: error: ...`` is printed here and ``SystemExit(1)``
    is returned, which passes through Hydra's job runner untouched (Hydra would add two lines
    of its own around a compact error). In a sweep: Hydra's compact error, so the launcher
    records this job as failed and the sweep reports it as Hydra does. With
    ``HYDRA_FULL_ERROR=1`` Hydra shows the whole traceback, as it always does.
    """
    from hydra.types import RunMode

    error = outcome.as_user_error(exc, redactor)
    if HydraConfig.get().mode == RunMode.RUN and os.environ.get("HYDRA_FULL_ERROR") != "1":
        print(str(error), file=sys.stderr, flush=True)
        return SystemExit(1)
    return error


@hydra.main(version_base="1.3", config_path="pkg://vpcframe.conf", config_name="config")
def _hydra_entry(cfg: DictConfig) -> float | None:
    return run_job(cfg)


def main() -> None:
    """Console-script entry: register plugin configs, check the plugin keys of the command
    line, then hand over to Hydra (``vpcframe new-plugin ...`` goes to
    :mod:`vpcframe.cli.new_plugin` instead).

    A job stopped by SIGTERM / SIGINT exits 143 / 130 with one line on stderr.
    """
    if sys.argv[1:2] == ["new-plugin"]:
        from vpcframe.cli.new_plugin import main as new_plugin_main

        sys.exit(new_plugin_main(sys.argv[2:]))
    if help_fast.wants_app_help(sys.argv[1:]):
        help_fast.share_repository_copies()  # the process prints the help and exits
    install_redaction(secrets_of_command_line(sys.argv[1:], os.environ))
    apply_plugin_switches(sys.argv[1:])  # plugins.disable=[...] before any plugin is listed
    for error in register_configs():
        # Reported, not fatal: only a run that selects the broken plugin fails.
        print(f"vpcframe: warning: {error}", file=sys.stderr)
    try:
        check_argv(sys.argv[1:])  # plugin keys and broken plugins, before Hydra composes
    except (PluginError, ValueError) as exc:
        print(f"vpcframe: error: {exc}", file=sys.stderr)
        sys.exit(1)
    signals.install(sweep_parent=True)  # #27: a sweep's process stops its joblib workers
    try:
        _hydra_entry()
    except signals.JobInterrupted as exc:
        # In a sweep: its parent run ends KILLED and the line says what its jobs did (#23).
        from vpcframe.tracking.sweep import end_after_signal

        detail = end_after_signal()
        signals.report_and_exit(exc, detail or "(MLflow run ended KILLED, job folder marked INTERRUPTED)")
    except SlurmJobStuck as exc:  # #23: a SLURM job that can never start; its array is cancelled
        from vpcframe.tracking.sweep import end_after_signal

        print(f"vpcframe: error: {exc} {end_after_signal('FAILED') or ''}".rstrip(), file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
