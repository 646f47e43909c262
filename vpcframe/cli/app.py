"""The ``vpcframe`` console script: a Hydra app that runs one experiment per job.

    vpcframe                                   # the default experiment
    vpcframe strategy=time strategy.K=100      # any plugin by its entry-point name
    vpcframe -m strategy=time,location seed=0,1   # a sweep (one MLflow parent run)
    vpcframe --cfg job                         # print the composed config
"""

from __future__ import annotations

import logging
import os
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from vpcframe.cli import interpreter, outcome, signals
from vpcframe.config.digest import config_hash
from vpcframe.config.plugin_overrides import apply_plugin_switches, check_argv
from vpcframe.config.store import register_configs
from vpcframe.plugins.registry import PluginError
from vpcframe.tracking import names
from vpcframe.tracking.objective import parse_objective
from vpcframe.tracking.params import job_run_name
from vpcframe.tracking.redact import install_redaction, secrets_of_command_line
from vpcframe.tracking.slurm import slurm_tags
from vpcframe.tracking.sweep_labels import job_params, job_tags, parent_tags

log = logging.getLogger("vpcframe")


def run_job(cfg: DictConfig) -> float | None:
    """One Hydra job: validate, open the MLflow run, run the experiment, record it, end the run.

    Returns the value of ``tracking.objective`` (default ``test/sr_top5``; always to maximise)
    for Hydra sweepers. With ``tracking.skip_completed`` a job whose config already has a
    FINISHED run returns that run's objective without running (``vpcframe.tracking.completed``).
    How a failed or interrupted job ends is :mod:`vpcframe.cli.outcome`.
    """
    # Imported here, not at the top: `vpcframe --help` / `--cfg job` never load torch or mlflow.
    with interpreter.long_lived_imports():
        from vpcframe.pipeline import build_parts, run_experiment
        from vpcframe.tracking import offline
        from vpcframe.tracking.completed import CONFIG_HASH_TAG, completed_metrics
        from vpcframe.tracking.experiment import record_experiment
        from vpcframe.tracking.mlflow_run import parent_run_id_from_env, start_job_run
        from vpcframe.training import checkpoints

    signals.install()
    hydra_cfg = HydraConfig.get()
    job_dir = Path(hydra_cfg.runtime.output_dir)
    redactor = secrets_of_command_line(sys.argv[1:], os.environ, str(cfg.tracking.uri))
    install_redaction(redactor)
    if hydra_cfg.output_subdir is not None:
        redactor.rewrite_tree(job_dir / str(hydra_cfg.output_subdir))
    redactor.rewrite_file(job_dir.parent / "multirun.yaml")  # a sweep's copy of the overrides
    resolved = OmegaConf.to_container(cfg, resolve=True)
    try:
        objective = parse_objective(cfg.tracking.objective, cfg.metrics)  # direction: #24
        offline.apply_server_timeout(cfg.tracking.server_timeout_s)  # reliab-b #27.3: bounded waits
        parts = build_parts(cfg)  # every parameter checked before the run exists
        digest = config_hash(resolved)
        if cfg.tracking.skip_completed:
            done = completed_metrics(str(cfg.tracking.uri), str(cfg.tracking.experiment), digest)
            if done is not None:
                return objective.value(done)
        overrides = redactor(" ".join(hydra_cfg.overrides.task))
        (job_dir / names.CONFIG_ARTIFACT).write_text(redactor(OmegaConf.to_yaml(resolved)))
        with signals.deferred():
            run = start_job_run(
                tracking_uri=str(cfg.tracking.uri),
                experiment=str(cfg.tracking.experiment),
                # redacted: a name may pull a secret in (${oc.env:MLFLOW_TRACKING_PASSWORD})
                run_name=redactor(cfg.tracking.run_name or job_run_name(resolved, hydra_cfg)),
                tags={names.OVERRIDES_TAG: overrides or "(none)", "vpcframe.output_dir": str(job_dir),
                      CONFIG_HASH_TAG: digest, **slurm_tags()},  # slurm.job_id... under SLURM
                parent_run_id=parent_run_id_from_env(),
                artifact_location=cfg.tracking.artifact_location,
            )
            offline.guard(run, job_dir)  # reliab-b #27.3: a lost server → journal, one line
        outcome.on_run_started(run, job_dir, redactor)  # #27: owner tags, last-chance write
    except Exception as exc:
        outcome.mark_job_dir(job_dir, exc, redactor)
        if outcome.is_user_error(exc):
            raise _user_error(exc, redactor) from exc
        raise
    try:
        # Leaving the block ends the run FINISHED, or FAILED / KILLED by the exception that
        # leaves it (JobRun); the job folder's marker and error.txt come first (outcome).
        with run, outcome.recorded(run, job_dir, redactor):
            resume_from = checkpoints.register_job(resolved, cfg, run)
            run.log_params(redactor.mapping(job_params(resolved)))  # #21: what a reader needs
            run.set_tags(redactor.mapping(job_tags(resolved, parent_tags(run))))
            run.log_artifact(job_dir / names.CONFIG_ARTIFACT)
            result = run_experiment(parts, job_dir, run)
            record_experiment(result, run, parts.plots, cfg.tracking)
            if resume_from:
                log.info("resumed the fit of MLflow run %s", resume_from)
    except BaseException as caught:
        exc = outcome.as_interrupt(caught)
        signals.worker_job_ended(exc)  # #27: a joblib worker tells the sweep it has unwound
        if isinstance(exc, Exception) and outcome.is_user_error(exc):
            raise _user_error(exc, redactor) from exc
        if exc is not caught:
            raise exc from caught
        raise
    return objective.value(result.metrics)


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


if __name__ == "__main__":
    main()
